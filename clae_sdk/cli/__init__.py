"""The ``clae`` command line: one module per command group, plugins add their own."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the commands are imported when the app is made: see run()
    import typer


def _add_builtin_commands(app: typer.Typer) -> None:
    from clae_sdk.cli import base as base_cmd
    from clae_sdk.cli import collect as collect_cmd
    from clae_sdk.cli import demo as demo_cmd
    from clae_sdk.cli import eval as eval_cmd
    from clae_sdk.cli import export as export_cmd
    from clae_sdk.cli import plugins as plugins_cmd
    from clae_sdk.cli import probe as probe_cmd
    from clae_sdk.cli import reproduce as reproduce_cmd
    from clae_sdk.cli import runfile as runfile_cmd
    from clae_sdk.cli import sae as sae_cmd
    from clae_sdk.cli import sim as sim_cmd
    from clae_sdk.cli import steer as steer_cmd
    from clae_sdk.cli import sweep as sweep_cmd
    from clae_sdk.cli import telemetry as telemetry_cmd

    app.command("plugins")(plugins_cmd.plugins)
    app.add_typer(sae_cmd.app, name="sae")
    app.command("collect")(collect_cmd.collect)
    app.command("probe")(probe_cmd.probe)
    app.add_typer(base_cmd.app, name="base")
    app.command("eval")(eval_cmd.evaluate)
    app.command("run")(runfile_cmd.run)
    app.command("reproduce")(reproduce_cmd.reproduce)
    app.command("sweep")(sweep_cmd.sweep)
    app.command("ship")(reproduce_cmd.ship)
    app.command("demo")(demo_cmd.demo)
    app.add_typer(sim_cmd.app, name="sim")
    app.add_typer(steer_cmd.app, name="steer")
    app.add_typer(telemetry_cmd.app, name="telemetry")
    app.add_typer(export_cmd.app, name="export")


def make_app() -> typer.Typer:
    """A fresh typer app with the built-in commands and every plugin's commands."""
    import typer

    from clae_sdk.plugins import get_registry, pm

    app = typer.Typer(
        name="clae",
        help="CLAE SDK: steer a frozen robot policy by editing one activation.",
        no_args_is_help=True,
        rich_markup_mode="rich",
        pretty_exceptions_enable=False,
        add_completion=False,
    )

    @app.callback()
    def _root() -> None:
        """CLAE SDK: steer a frozen robot policy by editing one activation."""

    _add_builtin_commands(app)
    registry = get_registry()
    for impl in pm.hook.clae_register_commands.get_hookimpls():
        try:
            impl.function(app=app)
        except Exception as exc:
            registry.errors.append(
                f"plugin {impl.plugin_name!r}: clae_register_commands failed: "
                f"{type(exc).__name__}: {exc}"
            )
    return app


INTERRUPTED = 130
"""The exit code of a command stopped by Ctrl-C."""
RAY_COMMANDS = ("run", "reproduce", "sweep")
"""The commands whose ``--ray`` alone (no address) starts a local Ray."""


def bare_ray(argv: list[str]) -> list[str]:
    """``argv`` with ``local`` after a ``--ray`` of a :data:`RAY_COMMANDS` command that is
    the last argument or is followed by an option (typer cannot make an option's value
    optional)."""
    if not argv or argv[0] not in RAY_COMMANDS:
        return list(argv)
    args: list[str] = []
    for i, arg in enumerate(argv):
        args.append(arg)
        if arg == "--ray" and (i + 1 == len(argv) or argv[i + 1].startswith("-")):
            args.append("local")
    return args


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; usage and input errors are one line on stderr with exit code 2."""
    import typer

    from clae_sdk.cli.options import refuse_non_finite
    from clae_sdk.cli.outputs import guard_outputs, interrupted_message
    from clae_sdk.errors import ClaeError
    from clae_sdk.plugins import get_registry

    app = make_app()
    for line in get_registry().errors:
        print(f"warning: {line}", file=sys.stderr)
    command = typer.main.get_command(app)
    refuse_non_finite(command)
    guard_outputs(command)
    try:
        result = command.main(args=bare_ray(sys.argv[1:] if argv is None else argv),
                              prog_name="clae", standalone_mode=False)
    except typer.TyperException as exc:  # usage errors (exit code 2) and other CLI errors
        ctx = getattr(exc, "ctx", None)
        hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        message = exc.format_message()
        if type(exc).__name__ == "NoArgsIsHelpError":  # help was printed already
            return 0
        print(message if "\n" in message else f"error: {message}{hint}", file=sys.stderr)
        return exc.exit_code
    except ClaeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (typer.Abort, KeyboardInterrupt):
        result = INTERRUPTED
    if result == INTERRUPTED:  # Ctrl-C (typer returns its exit code 130)
        print(interrupted_message(sys.argv[1:] if argv is None else argv), file=sys.stderr)
    return result if isinstance(result, int) else 0


def _emergency_stop(argv: list[str]) -> int | None:
    """``clae hw stop ...`` (not its ``--help``): the hardware bridge's emergency stop,
    before anything heavy (torch, the commands, typer) is imported; None: not that, or
    the bridge is not installed (typer's path then)."""
    if argv[:2] != ["hw", "stop"] or {"-h", "--help"} & set(argv[2:]):
        return None
    try:
        from clae_hw.estop import main as stop_main
    except ImportError:
        return None
    return stop_main(argv[2:])


def run() -> None:
    """Console-script entry point."""
    code = _emergency_stop(sys.argv[1:])
    sys.exit(main() if code is None else code)
