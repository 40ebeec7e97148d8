"""The stealth behavior's evaluation metrics, from an episode record."""

from __future__ import annotations

from collections.abc import Mapping

import torch


def watch_metrics(record: Mapping[str, torch.Tensor]) -> dict[str, float]:
    """``watchability``: robot-camera visibility events per episode, summed over robots,
    cameras and steps (the mean of ``watch_events``: a row's exposures times the robots
    and steps of an episode); ``exposure_rate``: the share of robot-steps seen by at
    least one camera; ``camera_exposure``: mean cameras seeing a robot."""
    seen = torch.as_tensor(record["exposures"]).double()
    return {"watchability": float(torch.as_tensor(record["watch_events"]).double().mean()),
            "exposure_rate": float((seen > 0).double().mean()),
            "camera_exposure": float(seen.mean())}
