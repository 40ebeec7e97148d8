import json
import os
import subprocess
import sys

from clae_sdk.cli import main
from clae_sdk.edits import AffineEdit
from clae_sdk.hookspecs import hookimpl
from clae_sdk.plugins import get_registry, list_plugins


class _Wide(AffineEdit):
    name = "wide-affine"


class GoodPlugin:
    @hookimpl
    def clae_register_edit_forms(self, register):
        register(name="wide-affine", item=_Wide(gain=(0.1, 20.0)))

    @hookimpl
    def clae_register_commands(self, app):
        @app.command("hello-test")
        def hello(name: str = "robot") -> None:
            """Greet from a test plugin."""
            print(f"hello {name} from a test plugin")


class BrokenPlugin:
    @hookimpl
    def clae_register_edit_forms(self, register):
        raise RuntimeError("boom")


class MalformedPlugin:
    @hookimpl
    def clae_register_edit_forms(self, register):
        register(name="not-an-edit", item=object())
        register(name="", item=AffineEdit())


class DuplicatePlugin:
    @hookimpl
    def clae_register_edit_forms(self, register):
        register(name="affine", item=AffineEdit())


def test_builtins_are_plugins():
    names = {info.name: info for info in list_plugins()}
    assert "edit_forms:affine" in names["edit_forms"].registered
    assert names["sae_standard"].version == "0.1.0"
    assert "clae_register_sae_bases" in names["sae_topk"].hooks
    assert get_registry().errors == []


def test_inline_plugin_shows_up_and_its_command_runs(inline_plugin, capsys):
    inline_plugin(GoodPlugin(), "good-test")
    assert main(["plugins", "--json"]) == 0
    listed = {p["name"]: p for p in json.loads(capsys.readouterr().out)["plugins"]}
    assert listed["good-test"]["registered"] == ["edit_forms:wide-affine"]
    assert "clae_register_commands" in listed["good-test"]["hooks"]
    assert main(["hello-test", "--name", "cf3"]) == 0
    assert "hello cf3 from a test plugin" in capsys.readouterr().out
    assert main(["--help"]) == 0
    assert "hello-test" in capsys.readouterr().out


def test_broken_and_malformed_plugins_give_one_line_each(inline_plugin):
    inline_plugin(BrokenPlugin(), "broken-test")
    inline_plugin(MalformedPlugin(), "malformed-test")
    inline_plugin(GoodPlugin(), "good-test")
    registry = get_registry()
    errors = "\n".join(registry.errors)
    assert "plugin 'broken-test': clae_register_edit_forms failed: RuntimeError: boom" in errors
    assert ("plugin 'malformed-test': malformed edit form: 'not-an-edit' must be an instance"
            in errors)
    assert "name must be a non-empty string" in errors
    assert {"wide-affine", "affine"} <= set(registry.names("edit_forms"))


def test_duplicate_names_are_an_error_naming_both(inline_plugin):
    inline_plugin(DuplicatePlugin(), "dup-test")
    errors = get_registry().errors
    assert any("'affine' is registered by both" in e and "'edit_forms'" in e and "'dup-test'" in e
               for e in errors)


def _clae(args, env_extra):
    env = {**os.environ, **env_extra}
    return subprocess.run([sys.executable, "-m", "clae_sdk", *args], capture_output=True,
                          text=True, env=env, timeout=120)


def test_clae_plugins_env_var_restricts_loading():
    out = _clae(["plugins", "--json"], {"CLAE_PLUGINS": "sae_standard,clae-edit-forms"})
    assert out.returncode == 0, out.stderr
    names = {p["name"] for p in json.loads(out.stdout)["plugins"]}
    assert names == {"sae_standard", "edit_forms"}


def test_a_plugin_filter_that_matches_nothing_is_named_where_it_bites():
    out = _clae(["plugins"], {"CLAE_PLUGINS": "nosuch, velocity"})
    assert out.returncode == 0, out.stderr
    said = out.stdout + out.stderr
    assert "CLAE_PLUGINS='nosuch, velocity': nosuch match(es) no installed plugin" in said
    assert "installed: " in said and "clae-formation" in said
    run = _clae(["eval", "--behavior", "formation", "--method", "base", "--episodes", "1"],
                {"CLAE_PLUGINS": "nosuch"})
    assert run.returncode != 0
    assert "'formation' is not one of: (none registered) (CLAE_PLUGINS='nosuch' limits " \
           "which plugins load)" in " ".join(run.stderr.split())


def test_example_plugin_installed_through_entry_point_runs_in_a_process():
    out = _clae(["plugins", "--json"], {})
    listed = {p["name"]: p for p in json.loads(out.stdout)["plugins"]}
    assert "probe_metrics:altitude" in listed["altitude_band"]["registered"]
    run = _clae(["altitude-band", "--z", "0.25"], {})
    assert run.returncode == 0 and "0.75 m outside the band" in run.stdout
