"""``clae eval --behavior B --method M``: JSON results, Table (a), one-line errors."""

import json

import pytest
from helpers import fused_sae, identity_actor

from clae_sdk.cli import main
from clae_sdk.collect import CollectConfig, collect_activations
from clae_sdk.metrics import GENERAL_METRICS
from clae_sdk.sae import save_sae
from clae_sdk.steering import save_actor

TINY = ["--behavior", "velocity", "--episodes", "2", "--batch", "2", "--seconds", "1", "--json"]
VELOCITY = {"velocity_error", "velocity_error_x", "velocity_error_y", "velocity_error_z"}


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    root = tmp_path_factory.mktemp("artifacts")
    sae_dir = save_sae(fused_sae(), root / "sae")
    data = collect_activations(CollectConfig(steps=60, envs=2, seed=0), progress=False)
    data.save(root / "acts.safetensors")
    run = root / "run"
    save_actor(identity_actor(9 + 3 + 6, 3), run / "actor")
    (run / "steer_config.json").write_text(json.dumps({
        "behavior": "velocity", "edit": "affine", "sae": str(sae_dir), "latents": [3, 0, 7],
        "policy": "base", "splice": "error_preserving"}))
    return {"sae": sae_dir, "acts": root / "acts.safetensors", "run": run}


def run_json(capsys, *args):
    assert main(["eval", *TINY, *args]) == 0, capsys.readouterr().err
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_methods_print_one_json_object_and_save_results(artifacts, tmp_path, capsys):
    base = run_json(capsys, "--method", "base", "--out", str(tmp_path / "base.json"))
    assert set(GENERAL_METRICS) | VELOCITY <= set(base)
    assert (base["method"], base["behavior"], base["scenario"]) == ("base", "velocity",
                                                                    "o_random")
    assert json.loads((tmp_path / "base.json").read_text()) == base
    fixed = run_json(capsys, "--method", "fixed-scalar", "--sae", str(artifacts["sae"]),
                     "--latents", "3,5", "--alpha", "0.5", "--out", str(tmp_path / "fs.json"))
    assert fixed["config"]["alpha"] == 0.5 and fixed["config"]["latent"] == 3
    assert fixed["velocity_error"] != base["velocity_error"]
    probe_dir = tmp_path / "lp"
    fitted = run_json(capsys, "--method", "linear-probe", "--activations",
                      str(artifacts["acts"]), "--linear-probe", str(probe_dir), "--eta", "0.1")
    assert (probe_dir / "config.json").is_file() and fitted["config"]["eta"] == 0.1
    loaded = run_json(capsys, "--method", "linear-probe", "--linear-probe", str(probe_dir),
                      "--eta", "0.1", "--out", str(tmp_path / "lp.json"))
    assert {k: loaded[k] for k in VELOCITY} == {k: fitted[k] for k in VELOCITY}
    clae = run_json(capsys, "--method", "clae", "--steer-run", str(artifacts["run"]),
                    "--out", str(tmp_path / "clae.json"))
    # the identity actor with the error-preserving splice is the base policy exactly
    assert {k: clae[k] for k in base if k not in ("method", "config")} == \
        {k: base[k] for k in base if k not in ("method", "config")}
    assert clae["config"]["splice"] == "error_preserving" and clae["config"]["latents"] == [3, 0, 7]

    assert main(["eval", "--table", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Table (a): velocity" in out and "table_a.md" in out
    table = json.loads((tmp_path / "table_a.json").read_text())
    assert [r["method"] for r in table["rows"]] == ["base", "fixed-scalar", "linear-probe", "clae"]
    assert table["columns"] == [*sorted(VELOCITY), "collision_free_rate", "success_rate",
                                "goal_distance"]
    assert table["rows"][0]["velocity_error"] == base["velocity_error"]
    md = (tmp_path / "table_a.md").read_text().splitlines()
    assert md[0].startswith("| method | velocity error (m/s) | x (m/s) |") and len(md) == 6
    stem = tmp_path / "out" / "t"
    assert main(["eval", "--table", str(tmp_path / "base.json"), "--table",
                 str(tmp_path / "clae.json"), "--table-out", str(stem)]) == 0
    assert len(json.loads(stem.with_suffix(".json").read_text())["rows"]) == 2


def test_a_missing_eta_is_swept_and_recorded(artifacts, tmp_path, capsys):
    result = run_json(capsys, "--method", "linear-probe", "--activations", str(artifacts["acts"]),
                      "--linear-probe", str(tmp_path / "lp"), "--sweep-episodes", "2",
                      "--seconds", "0.3")
    sweep = result["config"]["sweep"]
    assert sweep["parameter"] == "eta" and len(sweep["rows"]) == 7
    assert result["config"]["eta"] == sweep["chosen"] and sweep["seed"] == 1_000_004


@pytest.mark.parametrize("args, expected", [
    (["--behavior", "nope"], "formation, stealth, velocity"),
    (["--behavior", "velocity", "--method", "nope"],
     "'nope' is not one of: base, sae, fixed-scalar, linear-probe, multiplicative, clae"),
    (["--method", "clae"], "--method needs --behavior"),
    (["--behavior", "velocity", "--method", "fixed-scalar", "--alpha", "1"],
     "no shipped 'clae' artifacts for behavior 'velocity'"),
    (["--behavior", "velocity", "--method", "sae"], "give --sae DIR"),
    (["--behavior", "velocity", "--method", "linear-probe"], "give --linear-probe DIR"),
    (["--behavior", "velocity", "--method", "clae"], "give --steer-run DIR or --actor DIR"),
])
def test_bad_names_and_missing_artifacts_are_one_line_errors(args, expected, capsys, tmp_path,
                                                             monkeypatch):
    monkeypatch.setattr("clae_sdk.shipping.ARTIFACTS_DIR", tmp_path)  # nothing shipped
    assert main(["eval", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and len(err.splitlines()) == 1, err


def test_bad_latents_and_mismatched_runs_are_one_line_errors(artifacts, tmp_path, capsys):
    assert main(["eval", "--behavior", "velocity", "--method", "fixed-scalar", "--alpha", "1",
                 "--sae", str(artifacts["sae"]), "--latents", "999"]) == 2
    err = capsys.readouterr().err.strip()
    assert "latent index 999 out of range" in err and "0..59" in err
    assert len(err.splitlines()) == 1
    assert main(["eval", "--behavior", "velocity", "--method", "multiplicative",
                 "--steer-run", str(artifacts["run"])]) == 2
    err = capsys.readouterr().err.strip()
    assert "trained edit 'affine'" in err and "use --method clae" in err
    (tmp_path / "bad.json").write_text(json.dumps({"method": "mystery"}))
    assert main(["eval", "--table", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert "field 'method' is 'mystery'; accepted: base, sae, fixed-scalar" in err
