"""``--ray`` alone (the last argument, or followed by an option) means ``--ray local``: a
local Ray for this command; with Ray not installed it is the one-line error naming the
extra."""

from __future__ import annotations

from pathlib import Path

import clae_sdk
from clae_sdk.cli import bare_ray

VELOCITY = str(Path(clae_sdk.__file__).parent / "artifacts" / "runs" / "velocity" / "base.toml")


def test_a_bare_ray_gets_local_and_an_address_is_kept():
    assert bare_ray(["run", "f.toml", "--ray"]) == ["run", "f.toml", "--ray", "local"]
    assert bare_ray(["reproduce", "velocity", "--ray", "--quick"]) == [
        "reproduce", "velocity", "--ray", "local", "--quick"]
    assert bare_ray(["sweep", "f.toml", "--ray", "-h"]) == ["sweep", "f.toml", "--ray", "local",
                                                            "-h"]
    assert bare_ray(["run", "f.toml", "--ray", "head:6379", "--quick"]) == [
        "run", "f.toml", "--ray", "head:6379", "--quick"]
    assert bare_ray(["eval", "--ray"]) == ["eval", "--ray"]  # not a command that takes it
    assert bare_ray([]) == []


def test_a_bare_ray_without_ray_installed_names_the_extra(tmp_path, monkeypatch, capsys):
    from clae_sdk.cli import main
    from clae_sdk.runfile import ray_engine

    monkeypatch.setattr(ray_engine, "ray_installed", lambda: False)
    assert main(["run", VELOCITY, "--quick", "--out", str(tmp_path / "base"), "--ray"]) == 2
    err = capsys.readouterr().err
    assert "--ray needs Ray, which is not installed: pip install 'clae-sdk[ray]'" in err
    assert main(["run", VELOCITY, "--quick", "--ray", "--out", str(tmp_path / "base")]) == 2
    assert "--ray needs Ray" in capsys.readouterr().err
