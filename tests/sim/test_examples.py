"""The runnable simulator examples keep working."""

import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize("name, printed", [("sim_pettingzoo.py", "return per agent:"),
                                           ("sim_gym_vector.py", "observations: (32, 40)")])
def test_example_runs(name, printed, capsys):
    runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    assert printed in capsys.readouterr().out
