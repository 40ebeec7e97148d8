"""Run files: --print-config (defaults, round trip) and the checks made before any work."""

import tomllib

import pytest
from runfile_helpers import set_field, write_run

from clae_sdk.cli import main
from clae_sdk.collect import CollectConfig
from clae_sdk.errors import RunFileError
from clae_sdk.runfile import config_toml, load_run_config
from clae_sdk.runfile.schema import SECTIONS
from clae_sdk.steering.ppo import PPOConfig


def print_config(capsys, path, *extra):
    assert main(["run", str(path), "--print-config", *extra]) == 0, capsys.readouterr().err
    return capsys.readouterr().out


def test_print_config_shows_every_default_and_round_trips(tmp_path, capsys):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    text = print_config(capsys, empty)
    parsed = tomllib.loads(text)
    assert list(parsed) == list(SECTIONS)
    assert parsed["run"]["name"] == "empty" and parsed["run"]["out"] == "runs/empty"
    assert parsed["collect"]["steps"] == CollectConfig().steps
    assert parsed["steer"]["total_steps"] == PPOConfig().total_steps
    assert parsed["steer"]["w_track"] == 2.0 and parsed["steer"]["scenario"] == "o_random"
    assert parsed["sae"]["l1_coefficient"] == 1e-3  # the standard basis's field
    assert parsed["probe"]["metrics"] == ["velocity_x", "velocity_y", "velocity_z", "speed"]
    assert "# target_kl is unset" in text and "# path is unset" in text
    for name, spec in SECTIONS.items():  # every static field, set or commented as unset
        for field in spec.fields:
            assert field.name in parsed[name] or f"# {field.name} is unset" in text, field.name
    printed = tmp_path / "printed.toml"
    printed.write_text(text)
    assert print_config(capsys, printed) == text
    assert not (tmp_path / "runs").exists()


def test_print_config_takes_the_out_option_and_quick(tmp_path, capsys):
    path = write_run(tmp_path / "tiny.toml")
    parsed = tomllib.loads(print_config(capsys, path, "--out", str(tmp_path / "elsewhere")))
    assert parsed["run"]["out"] == str(tmp_path / "elsewhere")
    assert parsed["sae"]["d_sae"] == 16 and parsed["eval"]["alpha"] == 0.5
    assert parsed["eval"]["methods"] == ["base", "clae", "fixed-scalar", "linear-probe"]
    quick = tomllib.loads(print_config(capsys, _shipped("clae"), "--quick"))
    # 8192 / 10,000, raised to one 8 x 2 x 8 batch; the distillation capped at one episode
    assert quick["steer"]["total_steps"] == 128 and quick["steer"]["distill_episodes"] == 1
    assert quick["collect"]["steps"] == 20 and quick["eval"]["episodes"] == 1
    assert quick["sae"]["d_sae"] == 120 and quick["probe"]["k"] == 32  # sizes kept


def test_set_overrides_fields_of_the_file_and_is_checked_like_it(tmp_path, capsys):
    path = write_run(tmp_path / "tiny.toml")
    parsed = tomllib.loads(print_config(
        capsys, path, "--set", "steer.total_steps=512", "--set", "steer.head=gaussian",
        "--set", "sae.architecture=\"topk\"", "--set", "sae.k=4", "--set", "eval.alpha=0.25",
        "--set", "run.seed=7"))
    assert parsed["steer"]["total_steps"] == 512 and parsed["steer"]["head"] == "gaussian"
    assert parsed["sae"]["architecture"] == "topk" and parsed["sae"]["k"] == 4
    assert parsed["eval"]["alpha"] == 0.25 and parsed["run"]["seed"] == 7
    assert parsed["steer"]["num_envs"] == 2  # the file's other values stay
    cfg = load_run_config(path, overrides=["steer.w_track=3"])  # a behavior's task weight
    assert cfg.steer.task_weights == {"w_track": 3.0, "w_goal": 0.0, "teacher_gain": 1.0}
    for override, needle in [("steer.nope=1", "steer.nope: unknown field; accepted: behavior"),
                             ("steer.total_steps=many", "steer.total_steps"),
                             ("steer", "expected SECTION.FIELD=VALUE"),
                             ("steer.num_envs.x=1", "steer.num_envs.x: is a value, not a section"),
                             ("steer.head.x=1", "steer.head: expected a string")]:
        assert main(["run", str(path), "--set", override, "--print-config"]) == 2, override
        err = capsys.readouterr().err
        assert str(path) in err and needle in err and len(err.strip().splitlines()) == 1, err


def _shipped(name):
    from clae_sdk.runfile.reproduce import RUNS_DIR

    return RUNS_DIR / "velocity" / f"{name}.toml"


def test_basis_fields_follow_the_architecture(tmp_path):
    path = tmp_path / "topk.toml"
    path.write_text('[sae]\narchitecture = "topk"\nk = 6\n')
    cfg = load_run_config(path)
    assert cfg.sae.basis == {"apply_b_dec_to_input": True, "k": 6}
    assert "k = 6" in config_toml(cfg)
    path.write_text('[sae]\narchitecture = "standard"\nk = 6\n')
    with pytest.raises(RunFileError, match=r"sae\.k: unknown field; accepted: .*l1_coeff"):
        load_run_config(path)


def test_task_weights_reach_the_behavior(tmp_path):
    from clae_sdk.plugins import get_registry
    from clae_sdk.runfile.context import RunContext

    path = tmp_path / "w.toml"
    path.write_text("[steer]\nw_track = 3\nteacher_gain = 1.5\n")
    cfg = load_run_config(path)
    assert cfg.steer.task_weights == {"w_track": 3.0, "w_goal": 0.0, "teacher_gain": 1.5}
    behavior = RunContext(cfg).behavior
    registered = get_registry().get("behaviors", "velocity")
    assert behavior.config.w_track == 3.0 and registered.config.w_track == 2.0
    assert behavior.config.teacher_gain == 1.5 and registered.config.teacher_gain == 1.0


BAD_FIELDS = [  # (section, key, TOML value), words the error must contain
    ("policy", "nam", '"base"', ["policy.nam", "unknown field", "accepted: name"]),
    ("policy", "name", '"nope"', ["policy.name", "'nope'", "base"]),
    ("run", "seed", '"zero"', ["run.seed", "expected an integer", "'zero'", "a string"]),
    ("run", "device", '"tpu"', ["run.device", "'tpu'", "cpu, cuda, auto"]),
    ("collect", "steps", "1.5", ["collect.steps", "expected an integer"]),
    ("collect", "steps", "0", ["collect.steps", ">= 1"]),
    ("collect", "noise", '"yes"', ["collect.noise", "expected a boolean"]),
    ("collect", "scenario", '"nope"', ["collect.scenario", "'nope'", "o_random"]),
    ("sae", "architecture", '"nope"', ["sae.architecture", "'nope'", "standard, topk"]),
    ("sae", "lr", "[1]", ["sae.lr", "expected a number", "an array"]),
    ("probe", "metrics", '["speed", "nope"]', ["probe.metrics", "'nope'", "velocity_x"]),
    ("probe", "metrics", '"speed"', ["probe.metrics", "expected a list of strings"]),
    ("probe", "k", "17", ["probe.k", "d_sae=16"]),
    ("steer", "behavior", '"nope"', ["steer.behavior", "unknown behavior 'nope'",
                                     "formation, stealth, velocity"]),
    ("steer", "behavior", "3", ["steer.behavior", "expected a string"]),
    ("steer", "edit", '"nope"', ["steer.edit", "unknown edit form 'nope'",
                                 "available: affine, multiplicative"]),
    ("steer", "edit", '"fixed_scalar"', ["steer.edit", "affine, multiplicative"]),
    ("steer", "head", '"nope"', ["steer.head", "beta, gaussian, gaussian_tanh"]),
    ("steer", "splice", '"nope"', ["steer.splice", "reconstruction, error_preserving"]),
    ("steer", "totl_steps", "5", ["steer.totl_steps", "unknown field", "total_steps",
                                  "w_track"]),
    ("steer", "w_track", '"high"', ["steer.w_track", "expected a number"]),
    ("steer", "latents", "[0, 16]", ["steer.latents", "16 out of range", "d_sae=16"]),
    ("steer", "latents", "[1, 1]", ["steer.latents", "repeated"]),
    ("steer", "edit", '"multiplicative"', ["steer.edit", "'clae'", "accepted: affine"]),
    ("steer", "num_minibatches", "200", ["steer.total_steps", "minibatches"]),
    ("steer", "fade_near", "0.6", ["steer.fade_near", "0.6 with fade_far 0.0",
                                   "0 <= fade_near < fade_far"]),
    ("eval", "methods", '["nope"]',
     ["eval.methods", "'nope'", "base, sae, fixed-scalar, linear-probe, multiplicative, clae"]),
    ("eval", "methods", '["clae", "multiplicative"]', ["eval.methods", "separate"]),
    ("eval", "probe_target", '"velocity"', ["eval.probe_target", "COLUMN:TARGET"]),
]
BAD_SECTIONS = [
    ("[sea]\nx = 1\n", ["[sea]", "unknown section",
                        "accepted: run, policy, collect, sae, probe, steer, eval"]),
    ("stray = 1\n", ["stray", "outside any section", "run, policy"]),
]


def _fails_before_work(capsys, tmp_path, text, needles):
    """One line naming the file and the field; nothing written, not even the run dir."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    assert err.startswith(f"error: {path}: "), err
    for needle in needles:
        assert needle in err, (needle, err)
    assert not out.exists()


@pytest.mark.parametrize("section, key, value, needles", BAD_FIELDS)
def test_bad_fields_fail_before_any_work(tmp_path, capsys, section, key, value, needles):
    text = set_field(write_run(tmp_path / "x.toml").read_text(), section, key, value)
    _fails_before_work(capsys, tmp_path, text, needles)


@pytest.mark.parametrize("extra, needles", BAD_SECTIONS)
def test_bad_sections_fail_before_any_work(tmp_path, capsys, extra, needles):
    text = write_run(tmp_path / "x.toml").read_text()
    _fails_before_work(capsys, tmp_path, extra + text if "=" in extra.split("\n")[0]
                       else text + extra, needles)


def test_bad_toml_and_missing_files_are_one_line(tmp_path, capsys):
    path = tmp_path / "broken.toml"
    path.write_text("[run\n")
    assert main(["run", str(path), "--print-config"]) == 2
    assert "broken.toml: not valid TOML" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml: run file not found" in capsys.readouterr().err
