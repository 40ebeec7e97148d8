import torch
from clae_altitude_band import Altitude, OutsideBand

from clae_sdk.cli import main
from clae_sdk.plugins import get_registry


class _State:
    def __init__(self, z):
        self.position = torch.tensor([[0.0, 0.0, v] for v in z])


def test_reward_term_is_zero_inside_and_linear_outside():
    term = OutsideBand(low=1.0, high=2.0)
    out = term.compute(_State([0.5, 1.5, 2.0, 3.25]), None)
    assert torch.allclose(out, torch.tensor([0.5, 0.0, 0.0, 1.25]))


def test_probe_metric_reads_height():
    record = {"position": torch.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, 1.5]])}
    assert Altitude().compute(record).tolist() == [3.0, 1.5]


def test_installed_through_entry_point():
    registry = get_registry()
    assert registry.entries["probe_metrics"]["altitude"].plugin == "altitude_band"
    assert "outside_altitude_band" in registry.names("reward_terms")


def test_command_runs(capsys):
    assert main(["altitude-band", "--z", "2.5"]) == 0
    assert "0.50 m outside the band" in capsys.readouterr().out
