import json

import torch
from helpers import planted_dictionary

from clae_sdk.cli import main
from clae_sdk.dataset import ActivationDataset
from clae_sdk.probe import ProbeResult


def _dataset(tmp_path):
    x, _, codes = planted_dictionary(n=6000)
    traj = torch.arange(60).repeat_interleave(100)
    speed = codes[:, 3] + 0.05 * torch.randn(len(x))
    path = tmp_path / "acts.safetensors"
    ActivationDataset(x, traj, {"speed": speed}, {"policy": "synthetic"}).save(path)
    return path


def test_sae_train_eval_probe_end_to_end(tmp_path, capsys):
    data = _dataset(tmp_path)
    sae_dir = tmp_path / "sae"
    code = main(["sae", "train", "--activations", str(data), "--out", str(sae_dir),
                 "--d-sae", "64", "--param", "l1_coefficient=0.1", "--steps", "1500",
                 "--batch-size", "512", "--lr", "3e-3", "--json"])
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["explained_variance"] > 0.95
    assert main(["sae", "eval", "--sae", str(sae_dir), "--activations", str(data), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert abs(again["explained_variance"] - report["explained_variance"]) < 1e-6
    out = tmp_path / "probe.json"
    assert main(["probe", "--activations", str(data), "--sae", str(sae_dir), "--metric", "speed",
                 "--k", "2", "--out", str(out)]) == 0
    result = ProbeResult.load(out)
    assert len(result.selected) == 2 and max(result.scores) > 0.8


def test_bad_arguments_are_one_line_with_exit_2(tmp_path, capsys):
    data = _dataset(tmp_path)
    assert main(["sae", "train", "--activations", str(data), "--out", str(tmp_path / "s"),
                 "--architecture", "gated"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--architecture" in err and "standard, topk" in err
    assert main(["sae", "train", "--activations", str(data), "--out", str(tmp_path / "s"),
                 "--param", "sparsity=3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--param" in err and "l1_coefficient" in err and err.count("\n") == 0
    assert main(["sae", "eval", "--sae", str(tmp_path / "missing"), "--activations",
                 str(data)]) == 2
    assert "cfg.json: file not found" in capsys.readouterr().err
    assert main(["probe", "--activations", str(data), "--sae", str(tmp_path / "missing"),
                 "--metric", "speed", "--out", "x.json", "--k", "0"]) == 2
    err = capsys.readouterr().err
    assert "--k" in err and err.strip().count("\n") == 0


def test_non_finite_numbers_are_refused_naming_the_option(tmp_path, capsys):
    cases = [(["eval", "--behavior", "velocity", "--method", "fixed-scalar", "--alpha", "nan"],
              "'--alpha': nan is not a finite number"),
             (["eval", "--behavior", "velocity", "--method", "base", "--seconds", "inf"],
              "'--seconds': inf is not a finite number"),
             (["steer", "train", "--sae", str(tmp_path), "--out", str(tmp_path / "o"),
               "--ppo", "lr=nan"], "'lr=nan': lr must be a finite float"),
             (["hw", "fly", "udp://127.0.0.1:19999", "--link-timeout", "inf"],
              "'--link-timeout': inf is not a finite number")]
    for args, message in cases:
        assert main(args) == 2, args
        assert message in " ".join(capsys.readouterr().err.split())
    assert not (tmp_path / "o").exists()
