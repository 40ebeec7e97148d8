"""``clae run``: a tiny run end to end, its files, resume, and the late latent check."""

import json
import shutil

import pytest
import torch
from runfile_helpers import set_field, write_run

from clae_sdk.cli import main
from clae_sdk.errors import ClaeError
from clae_sdk.runfile import load_run_config
from clae_sdk.runfile.pipeline import run_pipeline
from clae_sdk.steering.table import load_results

METHODS = ["base", "clae", "fixed-scalar", "linear-probe"]
OUTPUTS = ["config.toml", "activations.safetensors", "sae/cfg.json", "sae/sae_weights.safetensors",
           "sae/history.json", "sae/metrics.json", "probe.json", "steer/steer_config.json",
           "steer/scalars.csv", "steer/checkpoint.pt", "steer/actor/config.json",
           "linear_probe/config.json", *(f"eval/{m}.json" for m in METHODS),
           "plots/sae_history.png", "plots/probe_scores.png", "plots/eval.png", "stages.json",
           "metrics.json"]
STAGE_OUTPUTS = ["activations.safetensors", "sae/cfg.json", "probe.json",
                 "steer/actor/config.json", *(f"eval/{m}.json" for m in METHODS)]


def last_statuses(run):
    invocations = json.loads((run / "stages.json").read_text())["invocations"]
    return {name: s["status"] for name, s in invocations[-1]["stages"].items()}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny")
    path = write_run(root / "tiny.toml")
    assert main(["run", str(path), "--out", str(root / "run")]) == 0
    return path, root / "run"


def test_a_run_writes_every_documented_file(tiny_run, capsys):
    path, run = tiny_run
    for name in OUTPUTS:
        assert (run / name).is_file(), name
    assert last_statuses(run) == {"collect": "done", "sae": "done", "probe": "done",
                                  "steer": "done", **{f"eval:{m}": "done" for m in METHODS}}
    assert json.loads((run / "sae/cfg.json").read_text())["d_sae"] == 16
    selected = json.loads((run / "probe.json").read_text())["selected"]
    record = json.loads((run / "steer/steer_config.json").read_text())
    assert record["latents"] == selected
    assert record["task_weights"] == {"w_track": 2.0, "w_goal": 0.0, "teacher_gain": 1.0}
    assert len(selected) == 3 and record["sae"] == str((run / "sae").resolve())
    results = load_results([run / "eval"])
    assert [r["method"] for r in results] == ["base", "fixed-scalar", "linear-probe", "clae"]
    assert all(r["episodes"] == 1 for r in results)
    summary = json.loads((run / "metrics.json").read_text())
    assert set(summary["eval"]) == set(METHODS) and summary["probe"]["selected"] == selected
    assert summary["steer"]["updates"] == 2 and summary["sae"]["d_sae"] == 16
    assert (run / "config.toml").read_text().startswith("# clae run file")


def test_resume_skips_finished_stages_and_reruns_missing_ones(tiny_run, capsys):
    path, run = tiny_run
    before = {name: (run / name).stat().st_mtime_ns for name in STAGE_OUTPUTS}
    (run / "eval" / "base.json").unlink()  # as if the run stopped during that stage
    assert main(["run", str(path), "--out", str(run), "--resume"]) == 0
    out = capsys.readouterr().out
    assert "[1/8] collect: skipped" in out and "[5/8] eval:base: done" in out
    statuses = last_statuses(run)
    assert statuses.pop("eval:base") == "done"
    assert set(statuses.values()) == {"skipped"}
    after = {name: (run / name).stat().st_mtime_ns for name in STAGE_OUTPUTS}
    assert {k: v for k, v in after.items() if k != "eval/base.json"} == \
        {k: v for k, v in before.items() if k != "eval/base.json"}
    assert len(json.loads((run / "stages.json").read_text())["invocations"]) == 2


def test_an_existing_run_needs_resume_and_the_same_config(tiny_run, tmp_path, capsys):
    path, run = tiny_run
    assert main(["run", str(path), "--out", str(run)]) == 2
    assert "already holds a run" in capsys.readouterr().err
    changed = tmp_path / "changed.toml"
    changed.write_text(set_field(path.read_text(), "steer", "total_steps", "512"))
    assert main(["run", str(changed), "--out", str(run), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "cannot resume with a different config" in err and "steer.total_steps" in err


def test_a_run_saved_before_a_new_field_resumes_with_the_field_at_its_default(tiny_run,
                                                                             tmp_path):
    path, run = tiny_run
    old = tmp_path / "old"
    shutil.copytree(run, old)
    config = old / "config.toml"
    lines = config.read_text().splitlines(keepends=True)
    kept = [line for line in lines if not line.startswith("warm_start_")]
    assert len(kept) == len(lines) - 6  # as written before the warm start existed
    config.write_text("".join(kept))
    assert main(["run", str(path), "--out", str(old), "--resume"]) == 0
    assert set(last_statuses(old).values()) == {"skipped"}
    changed = tmp_path / "warm.toml"
    changed.write_text(set_field(path.read_text(), "steer", "warm_start_episodes", "2"))
    config.write_text("".join(kept))
    with pytest.raises(ClaeError, match="steer.warm_start_episodes: None -> 2"):
        run_pipeline(load_run_config(changed, out=old), resume=True)


def test_every_stage_runs_with_the_runs_torch_threads(tmp_path, monkeypatch):
    """``run.threads`` is the torch thread count of every stage (the same seed trains the
    same weights only with the same count), and the caller's count comes back after."""
    import clae_sdk.runfile.pipeline as pipeline

    seen, real = [], pipeline.run_stage
    monkeypatch.setattr(pipeline, "run_stage", lambda ctx, stage, *rest: (
        seen.append((stage.name, torch.get_num_threads())), real(ctx, stage, *rest)))
    before = torch.get_num_threads()
    threads = 3 if before != 3 else 2  # not the count the test started with
    text = set_field(write_run(tmp_path / "x.toml").read_text(), "run", "threads",
                     str(threads))
    path = write_run(tmp_path / "pinned.toml", text=text)
    run_pipeline(load_run_config(path, out=tmp_path / "pinned"), progress=False, echo=str)
    assert [name for name, _ in seen][:4] == ["collect", "sae", "probe", "steer"]
    assert {count for _, count in seen} == {threads}
    assert torch.get_num_threads() == before
    assert f"threads = {threads}" in (tmp_path / "pinned" / "config.toml").read_text()


def test_reused_artifacts_and_a_late_latent_check(tiny_run, tmp_path, capsys):
    """A run naming another run's SAE that does not exist yet when it is loaded: the latents
    are checked once the SAE is there, before the steering policy is trained."""
    _, run = tiny_run
    text = write_run(tmp_path / "x.toml").read_text()
    for section, key, value in [("collect", "path", '"../tiny/activations.safetensors"'),
                                ("sae", "path", '"../tiny/sae"'),
                                ("steer", "latents", "[2, 40]")]:
        text = set_field(text, section, key, value)
    path = tmp_path / "late.toml"
    path.write_text(text)
    cfg = load_run_config(path, out=tmp_path / "runs" / "late")  # ../tiny/sae: not there yet
    (tmp_path / "runs" / "tiny").mkdir(parents=True)
    shutil.copy(run / "activations.safetensors", tmp_path / "runs" / "tiny")
    shutil.copytree(run / "sae", tmp_path / "runs" / "tiny" / "sae")
    with pytest.raises(ClaeError, match=r"steer\.latents: latent index 40 out of range.*"
                                        r"d_sae=16"):
        run_pipeline(cfg, progress=False, echo=lambda _: None)
    late = tmp_path / "runs" / "late"
    assert last_statuses(late) == {"collect": "reused", "sae": "reused"}
    assert not (late / "probe.json").exists() and not (late / "steer").exists()
    # now known when loading: fails before any work
    assert main(["run", str(path), "--out", str(tmp_path / "runs" / "again")]) == 2
    assert "steer.latents: latent index 40" in capsys.readouterr().err
    assert not (tmp_path / "runs" / "again").exists()


def test_a_missing_reused_artifact_names_the_field(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text(set_field(write_run(path).read_text(), "collect", "path", '"nope.st"'))
    cfg = load_run_config(path, out=tmp_path / "run")
    with pytest.raises(ClaeError, match=r"collect\.path: .*nope\.st not found"):
        run_pipeline(cfg, progress=False, echo=lambda _: None)
