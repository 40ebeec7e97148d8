"""``clae steer diagnose RUN.toml``: the signal check of a run file's reward."""

from runfile_helpers import write_run

from clae_sdk.cli import main


def test_diagnose_makes_the_run_s_sae_then_prints_every_reward_part(tmp_path, capsys):
    run = write_run(tmp_path / "tiny.toml", methods='["base", "clae"]')
    out = tmp_path / "out"
    code = main(["steer", "diagnose", str(run), "--out", str(out), "--rollouts", "2",
                 "--shuffles", "2"])
    text = capsys.readouterr().out
    assert code in (0, 1)  # 1: the total is noise, which a 2-env, 0.5 s run may well be
    assert "no SAE and probe yet: running collect, sae, probe" in text
    assert (out / "sae" / "cfg.json").is_file() and (out / "probe.json").is_file()
    assert "velocity, 128 decisions per update (2 rollouts, 2 shuffles)" in text
    for part in ("velocity_tracking", "stability", "crash", "total", "verdict: "):
        assert part in text
    assert not (out / "steer").exists()  # nothing is trained
    # a second check finds the SAE and probe in place
    assert main(["steer", "diagnose", str(run), "--out", str(out), "--rollouts", "2",
                 "--shuffles", "2"]) == code
    assert "running collect" not in capsys.readouterr().out


def test_a_run_that_trains_no_steering_policy_is_refused(tmp_path, capsys):
    run = write_run(tmp_path / "base.toml", methods='["base"]')
    assert main(["steer", "diagnose", str(run), "--out", str(tmp_path / "o")]) != 0
    assert "trains no steering policy" in capsys.readouterr().err
