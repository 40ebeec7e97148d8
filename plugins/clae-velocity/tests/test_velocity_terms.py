"""The velocity reward term and probe metrics, by hand."""

from types import SimpleNamespace

import pytest
import torch
from clae_velocity.probes import probe_metrics
from clae_velocity.tracking import VelocityTracking


def test_tracking_is_minus_the_l1_velocity_error_of_each_robot():
    vel = torch.arange(24.0).view(2, 4, 3) / 10  # [E, N, 3]
    ref = torch.ones(2, 4, 3)
    context = SimpleNamespace(reference_velocity=lambda state: ref)
    reward = VelocityTracking().compute(SimpleNamespace(vel=vel), context)
    assert reward.shape == (2, 4)
    assert torch.allclose(reward, -(vel - ref).abs().sum(-1))
    assert float(reward[0, 0]) == pytest.approx(-(1.0 + 0.9 + 0.8))


def test_the_four_probe_metrics_read_each_axis_and_the_speed():
    metrics = probe_metrics()
    assert [m.name for m in metrics] == ["velocity_x", "velocity_y", "velocity_z", "speed"]
    record = {"velocity": torch.tensor([[3.0, 4.0, 12.0], [1.0, 0.0, 0.0]])}
    values = [m.compute(record).tolist() for m in metrics]
    assert values == [[3.0, 1.0], [4.0, 0.0], [12.0, 0.0], [13.0, 1.0]]
    assert all(m.columns == ("velocity",) for m in metrics)


def test_the_velocity_errors_are_means_of_the_norm_and_of_each_axis():
    from clae_velocity.metrics import velocity_errors

    record = {"velocity": torch.tensor([[3.0, 4.0, 0.0], [1.0, 1.0, 1.0]]),
              "reference_velocity": torch.tensor([[0.0, 0.0, 0.0], [1.0, 3.0, -1.0]])}
    errors = velocity_errors(record)  # errors (3, 4, 0) and (0, -2, 2)
    assert errors == pytest.approx({"velocity_error": (5.0 + 8 ** 0.5) / 2,
                                    "velocity_error_x": 1.5, "velocity_error_y": 3.0,
                                    "velocity_error_z": 1.0})
    batched = {k: v.view(1, 2, 3) for k, v in record.items()}  # [T, N, 3] records too
    assert velocity_errors(batched) == pytest.approx(errors)
