"""The software Crazyflie's TOCs: read from the firmware app source, never drifting."""

from __future__ import annotations

import re
import struct
from pathlib import Path

import pytest
from clae_hw.appsource import default_source, load_tocs, parse_app_source
from clae_hw.toc import LOG_CODES, PARAM_CODES, Toc, TocEntry, pack_value

PARAM_TYPES = {"UINT8": 0x08, "UINT16": 0x09, "UINT32": 0x0A, "INT8": 0x00, "INT16": 0x01,
               "INT32": 0x02, "FLOAT": 0x06}
LOG_TYPES = {"UINT8": 1, "UINT16": 2, "UINT32": 3, "INT8": 4, "INT16": 5, "INT32": 6,
             "FLOAT": 7, "FP16": 8}


def _declared(text: str, family: str) -> dict[str, str]:
    """``{group.name: TYPE}`` of every ``<family>_ADD...`` line, by a plain line scan
    (independent of the parser under test)."""
    out, group = {}, None
    for line in text.splitlines():
        start = re.search(rf"\b{family}_GROUP_START\((\w+)\)", line)
        if start:
            group = start.group(1)
        add = re.search(rf"\b{family}_ADD\w*\(\s*{family}_(\w+)[^,]*,\s*(\w+)", line)
        if add and group:
            out[f"{group}.{add.group(2)}"] = add.group(1)
        if re.search(rf"\b{family}_GROUP_STOP\(", line):
            group = None
    return out


def test_toc_has_every_app_param_and_log_variable() -> None:
    """Every ``clae.*`` param and ``claeEdit/claeLat/claeTime.*`` log variable of
    firmware/app/src/clae_app_params.c is served, with its type; plus the standard ones."""
    text = default_source().read_text()
    params = {k: v for k, v in _declared(text, "PARAM").items() if k.startswith("clae.")}
    logs = {k: v for k, v in _declared(text, "LOG").items()
            if k.split(".")[0] in ("claeEdit", "claeLat", "claeTime")}
    assert len(params) >= 10 and len(logs) >= 20, "the firmware file's layout changed"
    assert {f"claeEdit.p{i}" for i in range(6)} <= set(logs)
    tocs = load_tocs()
    for name, kind in params.items():
        assert name in tocs.params, name
        assert tocs.params.entries[tocs.params.id_of(name)].type & 0x0F == PARAM_TYPES[kind]
    for name, kind in logs.items():
        assert name in tocs.logs, name
        assert tocs.logs.entries[tocs.logs.id_of(name)].type == LOG_TYPES[kind]
    for name in ["stateEstimate." + v for v in ("x", "y", "z", "vx", "vy", "vz", "roll",
                                                 "pitch", "yaw")] + ["pm.vbat"]:
        assert tocs.logs.entries[tocs.logs.id_of(name)].type == LOG_TYPES["FLOAT"]
    for name in ("commander.enHighLevel", "stabilizer.controller"):
        assert tocs.params.entries[tocs.params.id_of(name)].type == PARAM_TYPES["UINT8"]


SOURCE = """
#include "x.h"
#define MY_RADIUS 0.25f
enum { MODE_A = 3, MODE_B };
typedef struct { float goal[3]; uint8_t mode; uint16_t tmo; float r; } s_t;
s_t s = { .goal = {0.0f, -1.5f, 2.0f}, .mode = MODE_B, .tmo = 700u, .r = MY_RADIUS };
static int32_t counter = -4;
/* PARAM_ADD(PARAM_UINT8, commented, &s.mode) */
PARAM_ADD(PARAM_UINT8, outside, &s.mode)
PARAM_GROUP_START(grp)
PARAM_ADD(PARAM_FLOAT, goalY, &s.goal[1])   // a comment
PARAM_ADD(PARAM_FLOAT, goalZ, &s.goal[2])
PARAM_ADD(PARAM_UINT8 | PARAM_RONLY, mode, &s.mode)
PARAM_ADD_CORE(PARAM_UINT16 | PARAM_PERSISTENT, tmo, &s.tmo)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, r, &s.r, changed)
PARAM_ADD(PARAM_INT32, cnt, &counter)
PARAM_ADD(PARAM_WEIRD, bad, &s.mode)
PARAM_ADD(PARAM_FLOAT,
          split, &s.goal[0])
PARAM_GROUP_STOP(grp)
LOG_GROUP_START(lg)
LOG_ADD_CORE(LOG_FLOAT, a, &s.r)
LOG_ADD_BY_FUNCTION(LOG_UINT8, b, &fn)
LOG_ADD(LOG_INT16, c, &x)
LOG_GROUP_STOP(lg)
"""


def test_parser_tolerates_new_entries_and_reads_defaults(tmp_path: Path) -> None:
    """Flags, multi-line calls, comments, callbacks and core variants are read; unknown
    types and entries outside a group are skipped with a warning; defaults come from the
    initializer, #defines and enums."""
    source = tmp_path / "src" / "app_params.c"
    source.parent.mkdir()
    source.write_text(SOURCE)
    app = parse_app_source(source)
    params = {e.full_name: e for e in app.params}
    assert list(params) == ["grp.goalY", "grp.goalZ", "grp.mode", "grp.tmo", "grp.r",
                            "grp.cnt", "grp.split"]
    assert [e.full_name for e in app.logs] == ["lg.a", "lg.b", "lg.c"]
    assert [e.type for e in app.logs] == [7, 1, 5]
    assert params["grp.goalY"].default == -1.5 and params["grp.goalZ"].default == 2.0
    assert params["grp.mode"].default == 4 and params["grp.mode"].readonly
    assert params["grp.tmo"].default == 700 and params["grp.tmo"].persistent
    assert params["grp.tmo"].type & 0x0F == 0x09
    assert params["grp.r"].default == 0.25 and params["grp.cnt"].default == -4
    assert len(app.warnings) == 2
    assert any("outside" in w for w in app.warnings)
    assert any("PARAM_WEIRD" in w for w in app.warnings)


def test_toc_crc_changes_with_the_toc() -> None:
    """The CRC (cflib's cache key) is a function of the entries: a new entry, a new type or
    a new name changes it; the same entries give the same CRC."""
    base = [TocEntry("g", "a", 7), TocEntry("g", "b", 1)]
    crc = Toc(base, "log").crc
    assert Toc(list(base), "log").crc == crc
    assert Toc([*base, TocEntry("g", "c", 7)], "log").crc != crc
    assert Toc([TocEntry("g", "a", 6), base[1]], "log").crc != crc
    assert Toc([TocEntry("g", "z", 7), base[1]], "log").crc != crc
    with pytest.raises(ValueError):
        Toc([TocEntry("g", "a", 0x42)], "log")


def test_pack_value_casts_like_the_firmware() -> None:
    """Floats into integer fetch types are truncated and saturated; fp16 and float pack."""
    assert pack_value("B", 300.7) == b"\xff"
    assert pack_value("b", -3.9) == struct.pack("<b", -3)
    assert pack_value("H", -1) == b"\0\0"
    assert pack_value("I", float("nan")) == b"\0\0\0\0"
    assert struct.unpack("<e", pack_value("e", 1.5))[0] == 1.5
    assert struct.unpack("<f", pack_value("f", 0.1))[0] == pytest.approx(0.1)
    assert set(LOG_CODES) == set(range(1, 9)) and PARAM_CODES[0x06] == "f"
