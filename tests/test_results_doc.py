"""docs/results.md shows every shipped results table as it is (no hand-copied numbers drift)."""

import json
from pathlib import Path

import pytest

from clae_sdk.runfile.load import read_toml
from clae_sdk.runfile.reproduce import RUNS_DIR, shipped_behaviors
from clae_sdk.shipping import shipped_dir
from clae_sdk.steering.table import table_stem

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = [b for b in shipped_behaviors() if (shipped_dir(b) / f"{table_stem(b)}.md").is_file()]


def test_velocity_ships_its_table():
    assert "velocity" in SHIPPED


@pytest.mark.parametrize("behavior", SHIPPED)
def test_the_results_page_holds_the_shipped_table(behavior):
    table = (shipped_dir(behavior) / f"{table_stem(behavior)}.md").read_text()
    page = (ROOT / "docs" / "results.md").read_text()
    for line in table.strip().splitlines():
        assert line in page, line


@pytest.mark.parametrize("behavior", SHIPPED)
def test_the_shipped_results_are_the_1000_episode_evaluations_of_every_method(behavior):
    rows = json.loads((shipped_dir(behavior) / f"{table_stem(behavior)}.json").read_text())
    assert [r["method"] for r in rows["rows"]] == ["base", "sae", "fixed-scalar",
                                                   "linear-probe", "multiplicative", "clae"]
    for method, run in (("clae", "clae"), ("multiplicative", "multiplicative")):
        result = json.loads((shipped_dir(behavior) / run / "eval" / f"{method}.json")
                            .read_text())
        steer = read_toml(RUNS_DIR / behavior / f"{run}.toml")["steer"]
        assert result["episodes"] == 1000
        assert result["config"]["action_repeat"] == steer["action_repeat"] > 1
