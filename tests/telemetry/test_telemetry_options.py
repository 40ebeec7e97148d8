"""Zenoh options and the opt-in telemetry flags of episode-running commands."""

from typing import Annotated

import pytest
import typer
from typer.testing import CliRunner

from clae_sdk.errors import ClaeError
from clae_sdk.telemetry import (
    TelemetryOptions,
    TelemetrySubscriber,
    ZenohOptions,
    build_publisher,
    listening_endpoints,
    loopback_options,
    with_telemetry_options,
)


@pytest.mark.parametrize(("options", "message"), [
    (ZenohOptions(config_file="missing.json5"), "--zenoh-config missing.json5: no such file"),
    (ZenohOptions(connect=["nonsense"]), "--connect 'nonsense': expected PROTOCOL/ADDRESS"),
    (ZenohOptions(listen=["tcp/127.0.0.1"]), "--listen tcp/127.0.0.1: cannot open"),
    (ZenohOptions(connect=["nope/1.2.3.4:5"]), "--connect nope/1.2.3.4:5: cannot open"),
])
def test_bad_zenoh_options_are_one_line_errors_naming_the_option(options, message):
    with pytest.raises(ClaeError) as info:
        options.open().close()
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_bad_zenoh_config_file_names_the_file(tmp_path):
    path = tmp_path / "zenoh.json5"
    path.write_text("{ mode: 'peer', listen: { endpoints: [ ")
    with pytest.raises(ClaeError, match=r"--zenoh-config .*zenoh.json5: not a valid zenoh config"):
        ZenohOptions(config_file=path).open()


def test_config_file_is_used_and_flags_override_it(tmp_path, listener):
    _, endpoint = listener
    path = tmp_path / "zenoh.json5"
    path.write_text('{ mode: "peer", scouting: { multicast: { enabled: false },'
                    ' gossip: { enabled: false } }, adminspace: { enabled: true },'
                    ' listen: { endpoints: ["tcp/127.0.0.1:0"] } }')
    session = ZenohOptions(config_file=path, connect=[endpoint]).open()
    try:
        assert listening_endpoints(session)[0].startswith("tcp/127.0.0.1:")
        assert session.info.peers_zid()  # linked to the listener through --connect
    finally:
        session.close()


def test_port_zero_is_resolved_to_the_real_port():
    session = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    try:
        (endpoint,) = listening_endpoints(session)
        assert endpoint.startswith("tcp/127.0.0.1:") and not endpoint.endswith(":0")
    finally:
        session.close()


def test_build_publisher_is_none_when_off_and_checks_flags():
    assert build_publisher(TelemetryOptions(enabled=False)) is None
    for options, flag in [(TelemetryOptions(True, run="a/b"), "--run"),
                          (TelemetryOptions(True, encoding="xml"), "--telemetry-encoding"),
                          (TelemetryOptions(True, rate_hz=0), "--telemetry-rate")]:
        with pytest.raises(ClaeError, match=flag):
            build_publisher(options)


def _episode_app(seen):
    app = typer.Typer()

    @app.command()
    @with_telemetry_options
    def evaluate(episodes: Annotated[int, typer.Option()] = 1, *,
                 telemetry: TelemetryOptions) -> None:
        seen.append(telemetry)
        pub = build_publisher(telemetry, config={"episodes": episodes})
        if pub is not None:
            pub.publish_episode({"episodes": episodes})
            pub.close()

    @app.command()
    def other() -> None:
        """A second command so the app keeps its subcommands."""

    return app


def test_flags_decorator_off_by_default_and_publishes_when_on(listener):
    session, endpoint = listener
    seen = []
    runner = CliRunner()
    assert runner.invoke(_episode_app(seen), ["evaluate"]).exit_code == 0
    assert seen[-1].enabled is False
    sub = TelemetrySubscriber(session, "ev")
    result = runner.invoke(_episode_app(seen), [
        "evaluate", "--episodes", "3", "--telemetry", "--run", "ev", "--connect", endpoint,
        "--no-scouting", "--telemetry-encoding", "binary", "--telemetry-rate", "25"])
    assert result.exit_code == 0, result.output
    options = seen[-1]
    assert (options.run, options.encoding, options.rate_hz) == ("ev", "binary", 25.0)
    assert options.zenoh.connect == [endpoint] and options.zenoh.scouting is False
    kinds = {m.kind: m.payload for m in sub.messages(timeout=1.0)}
    sub.close()
    assert kinds["episode"]["metrics"] == {"episodes": 3} and kinds["episode"]["enc"] == "binary"


def test_flags_decorator_bad_endpoint_is_a_clae_error():
    result = CliRunner().invoke(_episode_app([]), ["evaluate", "--telemetry", "--connect", "x"])
    assert isinstance(result.exception, ClaeError) and "--connect 'x'" in str(result.exception)
