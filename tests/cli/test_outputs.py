"""Output paths refused before any work, and Ctrl-C saying what was kept and how to go on."""

import os
from pathlib import Path

import pytest
from helpers import fused_sae

from clae_sdk.cli import main
from clae_sdk.cli.outputs import writable_problem
from clae_sdk.sae import save_sae

TINY = ["--envs", "2", "--num-steps", "8", "--seconds", "0.05", "--ppo", "num_minibatches=4",
        "--ppo", "update_epochs=2"]


@pytest.fixture(scope="module")
def sae_dir(tmp_path_factory):
    return save_sae(fused_sae(), tmp_path_factory.mktemp("sae") / "sae")


def test_writable_problem_tells_files_from_directories(tmp_path):
    """A file path that is a directory, a directory path that is a file, a parent that is
    a file, and a pseudo file system are refused; new paths under a writable dir pass."""
    (tmp_path / "f.txt").write_text("x")
    assert "is a directory" in writable_problem(tmp_path, directory=False)
    assert "is a file" in writable_problem(tmp_path / "f.txt", directory=True)
    assert "not a directory" in writable_problem(tmp_path / "f.txt" / "x.json", directory=False)
    assert "not writable" in writable_problem(Path("/proc/clae/result.json"), directory=False)
    assert writable_problem(tmp_path / "new" / "deeper", directory=True) is None
    assert writable_problem(tmp_path / "new" / "r.json", directory=False) is None
    assert not (tmp_path / "new").exists()  # checking creates nothing
    if os.geteuid() != 0:  # root writes anywhere on a normal file system
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        assert "not writable" in writable_problem(locked / "r.json", directory=False)


@pytest.mark.parametrize("out, needle", [
    ("{tmp}", "is a directory; give a file path"),
    ("/proc/clae/result.json", "not writable"),
])
def test_eval_refuses_an_unwritable_out_before_evaluating(out, needle, tmp_path, capsys):
    """``clae eval --out`` a directory or under /proc: a usage error naming --out, exit 2,
    and no evaluation ran (nothing was printed on stdout)."""
    code = main(["eval", "--policy", "base", "--episodes", "1",
                 "--seconds", "0.1", "--json", "--out", out.format(tmp=tmp_path)])
    captured = capsys.readouterr()
    assert code == 2
    assert "--out" in captured.err and needle in captured.err
    assert captured.out == ""


def test_steer_train_refuses_an_out_that_is_a_file(sae_dir, tmp_path, capsys):
    """A run directory that is an existing file is refused before training."""
    (tmp_path / "run").write_text("not a directory")
    code = main(["steer", "train", "--sae", str(sae_dir), "--latents", "1,2,3", "--out",
                 str(tmp_path / "run"), "--steps", "128", *TINY])
    err = capsys.readouterr().err
    assert code == 2 and "--out" in err and "is a file, not a directory" in err


def test_ctrl_c_says_what_was_kept_and_the_resume_command(sae_dir, tmp_path, capsys,
                                                           monkeypatch):
    """Ctrl-C during ``clae steer train``: exit 130, the run directory kept, and the
    command line that continues it with --resume."""
    import clae_sdk.steering as steering

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(steering, "train_ppo", interrupted)
    out = tmp_path / "run"
    argv = ["steer", "train", "--sae", str(sae_dir), "--latents", "1,2,3", "--out", str(out),
            "--steps", "128", *TINY]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert f"kept in {out}" in err
    assert "continue with: clae steer train" in err and err.rstrip().endswith("--resume")
