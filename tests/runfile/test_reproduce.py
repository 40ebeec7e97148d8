"""``clae reproduce velocity --quick``: every shipped run, shared artifacts, Table (a)."""

import contextlib
import io
import json
from pathlib import Path

import pytest

from clae_sdk.cli import main
from clae_sdk.runfile.reproduce import load_runs, manifest_jobs, shipped_behaviors, shipped_runs
from clae_sdk.steering.method_specs import METHODS, TRAINED_POLICIES

ROWS = ["base", "sae", "fixed-scalar", "linear-probe", "multiplicative", "clae"]


def test_every_table_has_shipped_run_files():
    assert shipped_behaviors() == ["velocity", "formation", "stealth", "ablations"]


@pytest.mark.parametrize("behavior", ["velocity", "formation", "stealth"])
def test_the_shipped_runs_load_and_cover_every_method(behavior, tmp_path):
    assert [p.stem for p in shipped_runs(behavior)][0] == "clae"
    configs = load_runs(behavior, tmp_path)
    table_methods = [m for m in METHODS if m not in TRAINED_POLICIES]  # those: ablations
    assert sorted(m for c in configs for m in c.eval.methods) == sorted(table_methods)
    first = configs[0]
    # formation and velocity edit 32 latents, stealth 16 (docs/results.md)
    latents = {"velocity": 32, "formation": 32, "stealth": 16}[behavior]
    assert (first.sae.d_sae, first.probe.k) == (120, latents)
    # every behavior distils its teacher for 16 episodes on the thrusts, then one PPO
    # update (velocity's at learning rate 0: the distilled policy ships); formation and
    # stealth from two seeds (the best kept); every edit faded near cylinders
    budget = {"velocity": (0, 5, 8192, 1), "stealth": (0, 5, 8192, 2),
              "formation": (0, 5, 8192, 2)}[behavior]
    steer = first.steer
    assert (steer.warm_start_episodes, steer.warm_start_window, steer.total_steps,
            steer.candidates) == budget
    assert (steer.distill_episodes, steer.distill_loss) == (16, "thrusts")
    assert steer.lr == (0.0 if behavior == "velocity" else 0.001)
    # velocity's edit fades out between 0.3 and 0.1 m from a cylinder, the others' between
    # 0.5 and 0.2; velocity's policy acts at 20 Hz, 96 units wide, fitted over every held
    # step for 8 passes at a rate falling to 1e-4; the others' at 10 Hz, 64 wide, at the
    # decision's step for 4 at a constant rate
    way = {"velocity": (0.1, 0.3, 5, 96, True, 8, 1e-4)}.get(
        behavior, (0.2, 0.5, 10, 64, False, 4, None))
    assert (steer.fade_near, steer.fade_far, steer.action_repeat, steer.hidden,
            steer.distill_hold, steer.distill_epochs, steer.distill_actor_lr_end) == way
    assert steer.splice == "error_preserving"
    assert first.collect.steps * first.collect.envs * first.collect.drones == 192_000
    for cfg in configs:
        assert cfg.steer.behavior == behavior
    trained = [c for c in configs if c.eval.methods[-1] in ("clae", "multiplicative")]
    assert len({(c.steer.warm_start_episodes, c.steer.total_steps, c.steer.candidates,
                 c.steer.distill_episodes, c.steer.fade_far, c.steer.lr, c.steer.hidden,
                 c.steer.action_repeat, c.steer.distill_hold, c.steer.distill_epochs,
                 c.steer.fade_near, c.steer.distill_actor_lr_end)
                for c in trained}) == 1
    for cfg in configs[1:]:  # everything after the first reuses its data, SAE and probe
        assert cfg.sae.path == "../clae/sae" and cfg.probe.path == "../clae/probe.json"
    assert not any(tmp_path.iterdir())


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """``clae reproduce velocity --quick``: its output directory and what it printed."""
    out = tmp_path_factory.mktemp("reproduce") / "rep"
    buffer = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stdout(buffer):
        patch.setenv("COLUMNS", "200")  # rich: room for the full method names
        assert main(["reproduce", "velocity", "--quick", "--out", str(out),
                     "--docs", str(out.parent / "docs")]) == 0
    return out, buffer.getvalue()


def test_reproduce_quick_runs_everything_and_prints_table_a(quick):
    out, text = quick
    assert "Table (a): velocity" in text
    table_lines = [line for line in text.splitlines() if line.startswith("│")]
    assert [line.split("│")[1].strip() for line in table_lines] == ROWS
    table = json.loads((out / "table_a.json").read_text())
    assert [r["method"] for r in table["rows"]] == ROWS
    assert len((out / "table_a.md").read_text().splitlines()) == 2 + len(ROWS)
    assert not (out / "multiplicative" / "sae").exists()  # shared, not made again
    def stages(run):
        return json.loads((out / run / "stages.json").read_text())["invocations"][0]["stages"]

    sae = stages("multiplicative")["sae"]
    assert sae == {"status": "reused", "seconds": sae["seconds"],
                   "output": str(out / "clae" / "sae")}
    assert list(stages("base")) == ["eval:base"]  # the base policy needs no SAE
    fixed = json.loads((out / "fixed_scalar" / "eval" / "fixed-scalar.json").read_text())
    assert fixed["config"]["sweep"]["episodes"] == 1  # alpha swept on the quick budget


def test_reproduce_draws_the_figures_and_copies_them_into_docs(quick):
    """OUT/figures: the learning curves of the two trained runs, base vs the run's own CLAE
    policy from above and the velocity traces; --docs gets them as velocity_<name>.png."""
    out, text = quick
    names = {"learning_curves.png", "top_down.png", "velocity_traces.png"}
    assert {p.name for p in (out / "figures").glob("*.png")} == names
    assert all((out / "figures" / n).stat().st_size > 10_000 for n in names)
    assert {p.name for p in (out.parent / "docs").iterdir()} == {f"velocity_{n}" for n in names}
    assert "copied into" in text


def test_shipping_a_reproduce_output_feeds_eval_and_the_demo(quick, tmp_path, monkeypatch):
    """``clae ship`` copies the artifacts (SAE path made relative); ``clae eval`` without
    artifacts and ``clae demo`` then use them."""
    out, _ = quick
    monkeypatch.setattr("clae_sdk.shipping.ARTIFACTS_DIR", tmp_path / "artifacts")
    assert main(["ship", "velocity", str(out)]) == 0
    shipped = tmp_path / "artifacts" / "velocity"
    record = json.loads((shipped / "multiplicative" / "steer" / "steer_config.json").read_text())
    assert record["sae"] == "../../clae/sae"
    assert not (shipped / "clae" / "activations.safetensors").exists()
    assert not (shipped / "clae" / "steer" / "checkpoint.pt").exists()
    assert (shipped / "table_a.md").is_file()
    args = ["--episodes", "1", "--batch", "1", "--seconds", "0.5", "--json"]
    for method, run in (("clae", "clae"), ("fixed-scalar", "fixed_scalar")):
        assert main(["eval", "--behavior", "velocity", "--method", method, *args,
                     "--out", str(tmp_path / f"{method}.json")]) == 0
        mine = json.loads((tmp_path / f"{method}.json").read_text())
        theirs = json.loads((out / run / "eval" / f"{method}.json").read_text())
        for key in ("velocity_error", "collision_free_rate"):
            assert mine[key] == theirs[key], (method, key)  # same artifacts, same episodes
    assert main(["demo", "velocity", "--out", str(tmp_path / "demo"), "--episodes", "1",
                 "--seconds", "1"]) == 0
    for name in ("velocity_traces.png", "top_down.png", "metrics.json"):
        assert (tmp_path / "demo" / name).stat().st_size > 1000
    metrics = json.loads((tmp_path / "demo" / "metrics.json").read_text())
    assert set(metrics) == {"base", "clae"}


def _numbers(path):
    return {k: v for k, v in json.loads(path.read_text()).items() if isinstance(v, int | float)}


def test_two_runs_at_a_time_make_what_one_at_a_time_makes(quick, tmp_path):
    """Velocity's manifest runs two at a time (the quick fixture), each on one thread: the
    first run's shared stages first, then every run in a worker; ``--jobs 1`` makes the
    same policies and every result to the last bit."""
    out, _ = quick
    assert manifest_jobs("velocity") == 2 and manifest_jobs("formation") == 1
    assert {c.run.threads for c in load_runs("velocity", tmp_path / "unused")} == {1}
    first, then = json.loads((out / "clae" / "stages.json").read_text())["invocations"]
    assert list(first["stages"]) == ["collect", "sae", "probe"]
    assert [(k, v["status"]) for k, v in then["stages"].items()] == [
        ("collect", "skipped"), ("sae", "skipped"), ("probe", "skipped"), ("steer", "done"),
        ("eval:sae", "done"), ("eval:clae", "done")]
    one = tmp_path / "one"
    assert main(["reproduce", "velocity", "--quick", "--jobs", "1", "--out", str(one)]) == 0
    assert len(json.loads((one / "clae" / "stages.json").read_text())["invocations"]) == 1
    evals = sorted(p.relative_to(out) for p in out.glob("*/eval/*.json"))
    assert len(evals) == len(ROWS)
    for path in evals:
        assert _numbers(one / path) == _numbers(out / path), path
    for run in ("clae", "multiplicative"):
        actor = Path(run) / "steer" / "actor" / "actor.safetensors"
        assert (one / actor).read_bytes() == (out / actor).read_bytes()


def test_a_run_that_fails_in_a_worker_stops_reproduce_naming_it(tmp_path, monkeypatch,
                                                                capsys):
    runs = tmp_path / "runs"
    (runs / "mine").mkdir(parents=True)
    (runs / "mine" / "reproduce.toml").write_text('runs = ["base", "broken"]\njobs = 2\n')
    (runs / "mine" / "base.toml").write_text(
        '[run]\nthreads = 1\n[steer]\nbehavior = "velocity"\n[eval]\nmethods = ["base"]\n')
    (runs / "mine" / "broken.toml").write_text(
        '[run]\nthreads = 1\n[collect]\npath = "../nowhere/activations.safetensors"\n'
        '[sae]\npath = "../nowhere/sae"\n[probe]\npath = "../nowhere/probe.json"\n'
        '[steer]\nbehavior = "velocity"\n[eval]\nmethods = ["fixed-scalar"]\n')
    monkeypatch.setattr("clae_sdk.runfile.reproduce.RUNS_DIR", runs)
    assert main(["reproduce", "mine", "--quick", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "run 'broken'" in err and "nowhere" in err and "not found" in err
    assert (tmp_path / "out" / "base" / "eval" / "base.json").is_file()  # the other ran
    (runs / "mine" / "reproduce.toml").write_text('runs = ["base"]\njobs = 0\n')
    assert main(["reproduce", "mine", "--quick", "--out", str(tmp_path / "again")]) == 2
    assert "reproduce.toml: jobs: expected an integer >= 1, got 0" in capsys.readouterr().err


def test_reproduce_names_the_behaviors_it_has(capsys):
    assert main(["reproduce", "nope", "--quick"]) == 2
    err = capsys.readouterr().err
    assert "no shipped runs for 'nope'" in err and "velocity" in err


def test_ablations_reuse_the_formation_run_and_label_their_rows(tmp_path, capsys):
    """``clae reproduce formation`` then ``ablations`` next to it (what ``all`` does): the
    ablations read the formation run's activations and SAE, train their own CLAE policy,
    and their table has one labelled row per design."""
    root = tmp_path / "rep"
    assert main(["reproduce", "formation", "--quick", "--out", str(root / "formation")]) == 0
    assert main(["reproduce", "ablations", "--quick", "--out", str(root / "ablations")]) == 0
    out = capsys.readouterr().out
    assert "Ablations: formation" in out
    table = json.loads((root / "ablations" / "table_ablations.json").read_text())
    assert [r["method"] for r in table["rows"]] == [
        "clae (Beta head)", "Gaussian head", "Gaussian-tanh head", "no SAE (raw activation)",
        "clae, distilled (Table (b))", "no SAE, distilled (Table (b)'s training)",
        "fine-tune the base policy", "from scratch"]
    raw = json.loads((root / "ablations" / "raw" / "steer" / "steer_config.json").read_text())
    assert raw["num_params"] == 60 and len(raw["latents"]) == 30  # every raw dimension
    # Table (b)'s policy evaluated again, and the no-SAE ablation distilled as it was
    rows = {r["method"]: r for r in table["rows"]}
    formation = json.loads((root / "formation" / "table_b.json").read_text())
    clae_b = next(r for r in formation["rows"] if r["method"] == "clae")
    again = rows["clae, distilled (Table (b))"]
    assert {k: again[k] for k in ("formation_error", "collision_free_rate")} == {
        k: clae_b[k] for k in ("formation_error", "collision_free_rate")}
    distilled = json.loads((root / "ablations" / "raw_distilled" / "steer" /
                            "train_config.json").read_text())
    shipped_way = json.loads((root / "formation" / "clae" / "steer" / "train_config.json")
                             .read_text())
    for key in ("distill_episodes", "distill_loss", "warm_start_episodes", "total_steps"):
        assert distilled[key] == shipped_way[key]
    assert json.loads((root / "ablations" / "raw_distilled" / "steer" / "steer_config.json")
                      .read_text())["num_params"] == 60
    head = json.loads((root / "ablations" / "gaussian" / "steer" / "train_config.json")
                      .read_text())
    assert head["head"] == "gaussian"
    # the ablations' own CLAE policy, trained as they are (PPO alone), on the formation SAE
    clae = json.loads((root / "ablations" / "clae" / "steer" / "train_config.json").read_text())
    assert (clae["head"], clae["warm_start_episodes"]) == ("beta", 0)
    assert head["total_steps"] == clae["total_steps"]
    assert json.loads((root / "ablations" / "gaussian" / "steer" / "steer_config.json")
                      .read_text())["latents"] == json.loads(
        (root / "ablations" / "clae" / "probe.json").read_text())["selected"]
    assert {p.name for p in (root / "formation" / "figures").glob("*.png")} == {
        "learning_curves.png", "top_down_square_to_square.png", "top_down_random_to_square.png"}
    for run in ("fine_tune", "scratch"):  # the base policy itself, trained at 100 Hz
        record = json.loads((root / "ablations" / run / "steer" / "steer_config.json")
                            .read_text())
        assert (record["training"], record["action_repeat"]) == (run.replace("_", "-"), 1)
        assert (root / "ablations" / run / "steer" / "policy" / "config.json").is_file()
        assert not (root / "ablations" / run / "sae").exists()
    # the manifest's curve groups; the pictures are formation's
    assert sorted(p.name for p in (root / "ablations" / "figures").glob("*.png")) == [
        "learning_curves_heads.png", "learning_curves_training.png"]
