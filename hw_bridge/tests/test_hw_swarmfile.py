"""The swarm file: a full example parses; every error names the file, the field and what
is accepted. Also the bridge's pure parts: names from the app source, log-block packing,
upload packets, the weights hash."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest
from bridge_helpers import REPO, VELOCITY
from clae_hw.appsource import default_source, load_tocs
from clae_hw.bridge.bundle import BundleInfo
from clae_hw.bridge.logs import MAX_BLOCK_BYTES, pack_blocks, plan_blocks
from clae_hw.bridge.names import load_names
from clae_hw.bridge.swarmfile import SwarmFileError, load_swarm, swarm_uris
from clae_hw.bridge.uploads import camera_packets, obstacle_packets
from clae_hw.sitl import ClaeAppModel
from clae_hw.sitl.logblocks import MAX_BLOCKS, MAX_OPS

GOOD = """
behavior = "formation"
bundle = "{bundle}"
side = 0.6
steer = true

[obstacles]
radius = 0.25
xy = [[1.0, 0.5], [-1.0, 2.0]]

[cameras]
radius = 2.0
rows = [[0.0, 3.0, 0.0, -1.0]]

[flight]
height = 0.8
land_seconds = 2.5
"""


def _drones(n: int, group_of=lambda i: i // 4) -> str:
    return "".join(f'\n[[drones]]\nuri = "radio://0/80/2M/E7E7E7E70{i}"\ngoal = [{i}.0, 1.0, '
                   f'1.0]\ngroup = {group_of(i)}\nstart = [{i}.0, 0.0, 0.0]\n' for i in range(n))


def _write(tmp_path: Path, text: str, name: str = "swarm.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_full_swarm_file_parses(tmp_path: Path) -> None:
    """Every section and field; the bundle path is taken relative to the file first."""
    (tmp_path / "bundles").symlink_to(VELOCITY.parent)
    path = _write(tmp_path, GOOD.format(bundle="bundles/clae") + _drones(8))
    spec = load_swarm(path)
    assert spec.behavior == "formation" and spec.bundle == VELOCITY.resolve()
    assert len(spec.drones) == 8 and spec.drones[5].group == 1 and spec.drones[5].goal == \
        (5.0, 1.0, 1.0) and spec.drones[5].start == (5.0, 0.0, 0.0)
    assert spec.obstacles == ((1.0, 0.5), (-1.0, 2.0)) and spec.obstacle_radius == 0.25
    assert spec.cameras == ((0.0, 3.0, 0.0, -1.0),) and spec.camera_radius == 2.0
    assert spec.flight.height == 0.8 and spec.flight.land_seconds == 2.5
    assert spec.flight.takeoff_seconds == 2.0  # default
    assert spec.world()["goals"][2] == [2.0, 1.0, 1.0]
    assert swarm_uris(path) == spec.uris


BUNDLE = str(VELOCITY)
ERRORS = [
    ("behavior = 'fly'\nbundle = '{b}'" + _drones(1),
     r"behavior: 'fly' is not one of velocity, formation, stealth"),
    ("bundle = '{b}'" + _drones(1), r"behavior: missing"),
    ("behavior = 'velocity'\nbundle = 'nowhere/clae'" + _drones(1),
     r"bundle: no bundle directory 'nowhere/clae' \(tried .*nowhere/clae or"),
    ("behavior = 'velocity'\nbundle = '{b}'\ncolour = 1" + _drones(1),
     r"unknown field\(s\) colour; accepted: behavior, bundle"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[[drones]]\nuri = 'radio://0/1/2M'\ngoal = [1, 2]",
     r"drones\[0\]\.goal: expected 3 numbers \[x, y, z\] \(m\), got \[1, 2\]"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[[drones]]\nuri = 'cf1'\ngoal = [1, 2, 1]",
     r"drones\[0\]\.uri: expected a cflib URI"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[[drones]]\nuri = 'udp://h:1'\ngoal = [1, 2, 1]"
     "\n[[drones]]\nuri = 'udp://h:1'\ngoal = [1, 2, 1]", r"drones\[1\]\.uri: udp://h:1 is also "
                                                         r"drones\[0\]\.uri"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[[drones]]\nuri = 'udp://h:1'\ngoal = [1, 2, 1]"
     "\ngroup = 300", r"drones\[0\]\.group: expected an integer from 0 to 255, got 300"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[[drones]]\nuri = 'udp://h:1'\ngoal = [1, 'a', 1]",
     r"drones\[0\]\.goal\[1\]: expected a finite number, got 'a'"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[[drones]]\nuri = 'udp://h:1'\nspeed = 2",
     r"drones\[0\]: unknown field\(s\) speed; accepted: uri, goal, group, start, vref"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[[drones]]\nuri = 'udp://h:1'",
     r"drones\[0\]: missing field 'goal'"),
    ("behavior = 'velocity'\nbundle = '{b}'", r"drones: missing"),
    ("behavior = 'stealth'\nbundle = '{b}'\n[cameras]\nrows = [[0, 0, 1, 1]]" + _drones(1),
     r"cameras\.rows\[0\]: the facing vector \(1, 1\) must have length 1"),
    ("behavior = 'stealth'\nbundle = '{b}'" + _drones(1),
     r"cameras\.rows: behavior stealth needs at least one camera"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[obstacles]\nxy = [" + ", ".join(["[0, 0]"] * 33)
     + "]" + _drones(1), r"obstacles\.xy: 33 obstacles; the firmware holds at most 32"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[obstacles]\nradius = -1" + _drones(1),
     r"obstacles\.radius: must be > 0"),
    ("behavior = 'formation'\nbundle = '{b}'" + _drones(6),
     r"drones\.group: behavior formation needs at least 4 drones per group \(group 1 has 2\)"),
    ("behavior = 'velocity'\nbundle = '{b}'\n[flight]\nheight = 0" + _drones(1),
     r"flight\.height: must be > 0"),
    ("behavior = 'velocity'\nbundle = '{b}'\nsteer = 'yes'" + _drones(1),
     r"steer: expected true or false"),
    ("behavior = 'velocity'\nbundle = [", r"not valid TOML"),
]


@pytest.mark.parametrize(("text", "message"), ERRORS, ids=[m[:30] for _, m in ERRORS])
def test_swarm_file_errors_name_the_file_and_field(tmp_path: Path, text: str,
                                                   message: str) -> None:
    path = _write(tmp_path, text.replace("{b}", BUNDLE))
    with pytest.raises(SwarmFileError, match=message) as caught:
        load_swarm(path)
    assert str(caught.value).startswith(str(path))


def test_missing_swarm_file_and_lenient_uris(tmp_path: Path) -> None:
    """No file: named. ``swarm_uris`` (for ``clae hw stop``) reads only the URIs, even if
    the rest of the file is wrong."""
    with pytest.raises(SwarmFileError, match="no such swarm file"):
        load_swarm(tmp_path / "none.toml")
    path = _write(tmp_path, "behavior = 'nonsense'\nbundle = 'missing'" + _drones(2))
    assert swarm_uris(path) == ["radio://0/80/2M/E7E7E7E700", "radio://0/80/2M/E7E7E7E701"]


def test_names_follow_the_app_source(tmp_path: Path) -> None:
    """The bridge finds params by the struct field they point at: renaming ``goalX`` in the
    source renames what deploy writes; removing the param is an error naming the file."""
    text = default_source().read_text()
    src = tmp_path / "app" / "src"  # the layout the parser reads headers from (../../core)
    src.mkdir(parents=True)
    (tmp_path / "core").symlink_to(default_source().parents[2] / "core")
    for header in default_source().parent.glob("*.h"):
        (src / header.name).write_text(header.read_text())
    renamed = src / "clae_app_params.c"
    renamed.write_text(text.replace("goalX,", "gx,"))
    names = load_names(renamed)
    assert names.vector("goal") == ("clae.gx", "clae.goalY", "clae.goalZ")
    assert names.behaviors == load_names().behaviors == {"velocity": 1, "formation": 2,
                                                          "stealth": 3}
    missing = src / "missing.c"
    missing.write_text("\n".join(line for line in text.splitlines() if "side," not in line))
    with pytest.raises(Exception, match=r"no param points at &clae_app_settings\.side"):
        load_names(missing)


def test_log_blocks_fit_26_bytes() -> None:
    """State, control, all 32 edit params and 16 latents the app logs: every block at most
    26 bytes, the state estimate complete, every variable exactly once, and within the
    firmware's log limits (16 blocks, 128 variables)."""
    names = load_names()
    sizes = {e.full_name: {1: 1, 2: 2, 3: 4, 4: 1, 5: 2, 6: 4, 7: 4, 8: 2}[e.type]
             for e in load_tocs().logs}
    assert (len(names.edit_params), len(names.latents)) == (32, 16)
    blocks = plan_blocks(names, sizes, edit_params=len(names.edit_params),
                         latents=len(names.latents))
    assert all(sum(sizes[v] for v in b.variables) <= MAX_BLOCK_BYTES for b in blocks)
    flat = [v for b in blocks for v in b.variables]
    assert len(flat) == len(set(flat)) and set(names.edit_params) <= set(flat)
    assert set(names.latents) <= set(flat)
    assert {b.name for b in blocks} >= {"state", "attitude", "control", "edit", "edit.5",
                                        "latents", "latents.2"}
    assert len(blocks) <= MAX_BLOCKS and len(flat) <= MAX_OPS
    assert [b.period_ms for b in blocks if b.name == "state"] == [10]
    assert len(pack_blocks("x", ["a", "b", "c"], {"a": 20, "b": 6, "c": 1}, 10)) == 2


def test_upload_packets_are_what_the_app_parses() -> None:
    """The packets of ``uploads`` give the app model (parsing as clae_app_obstacles.c) the
    same lists; empty lists clear."""
    model = ClaeAppModel()
    xy = [(0.5 * i, -0.25 * i) for i in range(7)]
    rows = [(1.0, 2.0, 0.0, 1.0), (-1.0, 0.5, 1.0, 0.0)]
    for packet in obstacle_packets(xy) + camera_packets(rows):
        assert len(packet) <= 30
        model.on_appchannel(packet)
    assert model.obstacles == xy and model.cameras == rows
    assert model.log_value("claeCtl.obstacles") == 7 and model.log_value("claeCtl.cameras") == 2
    for packet in obstacle_packets([]) + camera_packets([]):
        model.on_appchannel(packet)
    assert model.obstacles == [] and model.cameras == []


def test_weights_hash_and_edit_layout() -> None:
    """wHash is the first 4 bytes of the header's sha256, big-endian; the affine layout
    ``[m_1..m_K, c_1..c_K]`` maps onto the 16 logged edit params: the gains, then the
    offsets, of as many latents as fit."""
    from clae_hw.bridge.bundle import load_bundle_info

    shipped = load_bundle_info(VELOCITY)
    assert shipped.weights_hash == int.from_bytes(bytes.fromhex(shipped.sha256[:8]), "big")
    info = BundleInfo(REPO, "00" * 32, 0, "velocity", "affine", tuple(range(8)))
    assert info.edit_layout(16) == (list(range(8)), list(range(8, 16)))
    wide = BundleInfo(REPO, "00" * 32, 0, "velocity", "affine", tuple(range(10)))
    assert wide.edit_layout(16) == (list(range(8)), list(range(8, 16)))  # 8 of 10 shown
    mult = BundleInfo(REPO, "00" * 32, 0, "velocity", "multiplicative", tuple(range(8)))
    assert mult.edit_layout(16) == (list(range(8)), [])


def test_the_logged_params_hold_the_gain_offset_pairs_the_layout_reads() -> None:
    """For a 32-latent affine edit the app's 32 logged params are the gains, then the
    offsets, of its first 16 latents (clae_app_main.c), and edit_layout reads them so."""
    from clae_hw.bridge.bundle import logged_edit_sources
    from clae_hw.sitl.clae_app import EDIT_FORM_IDS, LOG_PARAMS

    header = (REPO / "firmware" / "core" / "clae_config.h").read_text()
    for form_id, form in EDIT_FORM_IDS.items():
        assert f"#define CLAE_EDIT_{form.upper()} {form_id}\n" in header
    app = (REPO / "firmware" / "app" / "src" / "clae_app.h").read_text()
    assert re.search(rf"#define CLAE_APP_LOG_PARAMS {LOG_PARAMS}\b", app)

    def logged_params(params, num_latents, edit):
        return [params[i] for i in logged_edit_sources(num_latents, edit, LOG_PARAMS)]

    params = [float(i) for i in range(64)]  # m_1..m_32 = 0..31, c_1..c_32 = 32..63
    logged = logged_params(params, 32, "affine")
    gains, offsets = BundleInfo(REPO, "00" * 32, 0, "velocity", "affine",
                                tuple(range(32))).edit_layout(len(logged))
    assert [logged[i] for i in gains] == params[:16]
    assert [logged[i] for i in offsets] == params[32:48]
    assert logged_params(params[:16], 8, "affine") == params[:16]  # everything fits
    assert logged_params(params, 64, "multiplicative") == params[:32]


def test_heartbeat_is_the_apps() -> None:
    """The bridge's heartbeat byte is the app's CLAE_APP_HEARTBEAT, the app's channel
    reader hands it to the link watchdog, and the watchdog's param and log are served."""
    import re

    from clae_hw.appsource import load_tocs
    from clae_hw.bridge.heartbeat import HEARTBEAT

    src = Path(__file__).resolve().parents[2] / "firmware" / "app" / "src"
    define = re.search(r"#define CLAE_APP_HEARTBEAT (\d+)", (src / "clae_app.h").read_text())
    assert define is not None and int(define.group(1)) == HEARTBEAT
    assert "p[0] == CLAE_APP_HEARTBEAT" in (src / "clae_app_obstacles.c").read_text()
    tocs = load_tocs()
    assert tocs.params.defaults()["clae.linkTmo"] == 1000
    assert "claeCtl.linkLost" in tocs.logs
