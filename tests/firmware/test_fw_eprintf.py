"""The format strings the app and the core print, checked against the firmware's printf.

The Crazyflie's DEBUG_PRINT ends in eprintf (crazyflie-firmware src/utils/src/eprintf.c),
which has no precision field for strings: ``DEBUG_PRINT("model %.16s...")`` sent it into an
endless loop and appMain never reached its 100 Hz loop. firmware/tools/eprintf_check.py
applies eprintf's rules to every printing call of firmware/app/src and firmware/core; it
needs no firmware checkout. With CRAZYFLIE_BASE set, its verdicts are also compared with
the firmware's own eprintf.c, compiled for the host and run on each format."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from clae_sdk.export.host import FIRMWARE

CHECKER = FIRMWARE / "tools" / "eprintf_check.py"


def _load():
    spec = importlib.util.spec_from_file_location("eprintf_check", CHECKER)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


check = _load()


def kinds(fmt: str, arguments: int | None = None) -> list[str]:
    return [p.kind for p in check.check_format(fmt, arguments)]


def test_the_old_start_up_message_hangs_eprintf():
    problems = check.check_format("CLAE: model %.16s..., steering %s\n", 2)
    assert [p.kind for p in problems] == ["hang"]
    assert "%.16" in problems[0].message


def test_the_old_source_line_fails_the_source_check():
    source = ('#define DEBUG_MODULE "CLAE"\n#include "debug.h"\nvoid f(const char *h) {\n'
              '  DEBUG_PRINT("model %.16s..., steering %s\\n", h, "on");\n}\n')
    problems = check.check_source(source, "old.c")
    assert [(p.kind, p.line, p.call) for p in problems] == [("hang", 4, "DEBUG_PRINT")]


@pytest.mark.parametrize("fmt", ["%.16s", "%.10f", "%-5d", "%+d", "% d", "%#x", "%*d",
                                 "%5.12f", "100%", "%.", "%08.3"])
def test_what_makes_eprintf_loop(fmt):
    assert kinds(fmt) == ["hang"]


@pytest.mark.parametrize("fmt,arguments", [
    ("%d %i %u %x %X %c %s %f", 8), ("%%", 0), ("100%% at %d", 1), ("%08X", 1), ("%4x", 1),
    ("%.3f", 1), ("%.9f", 1), ("%ld %lu %lx %lld %llu %llX", 6),
    ("plain text\n", 0),
])
def test_what_eprintf_prints(fmt, arguments):
    assert kinds(fmt, arguments) == []


@pytest.mark.parametrize("fmt", ["%p", "%e", "%g", "%o", "%hd", "%zu", "%lf", "%llf",
                                 "%5d", "%05d", "%10s", "%.3s", "%.s", "%.2d", "%.0f", "%.f",
                                 "%020x"])
def test_what_eprintf_misprints(fmt):
    assert "misprint" in kinds(fmt)


@pytest.mark.parametrize("fmt", ["%l", "%ll", "value %ll"])
def test_a_length_at_the_end_reads_past_the_string(fmt):
    assert kinds(fmt) == ["overread"]


def test_arguments_must_match_the_conversions():
    assert kinds("%d %s", 1) == ["misprint"]
    assert kinds("%d", 2) == ["misprint"]
    assert kinds("%p %d", 2) == ["misprint", "misprint"]  # %p consumes none
    assert kinds("%lf", 1) == ["misprint"]  # consumes one, prints nothing


def test_sources_are_scanned_like_the_preprocessor_would_see_them():
    source = "\n".join([
        '#define DEBUG_MODULE "M%"',  # the module name is part of DEBUG_PRINT's format
        '#define FMT "x=%d\\n"',
        "/* DEBUG_PRINT(\"%.16s\") in a comment */",
        "// consolePrintf(\"%-3d\");",
        'static const char *s = "DEBUG_PRINT(\\"%.5s\\")";',
        "void f(int x, const char *n) {",
        '  consolePrintf(FMT, x);',
        '  consolePrintf("%d" "%s", g(x, 2), n);',
        '  eprintf(putc, "%u\\n", (unsigned)x);',
        '  consolePrintf(n);',
        '  DEBUG_PRINT("ok\\n");',
        "}",
    ])
    calls = check.find_calls(source)
    assert [(c.name, c.format, c.arguments) for c in calls] == [
        ("consolePrintf", "x=%d\n", 1), ("consolePrintf", "%d%s", 2),
        ("eprintf", "%u\n", 1), ("consolePrintf", None, 0), ("DEBUG_PRINT", "M%: ok\n", 0)]
    problems = check.check_source(source)
    assert sorted((p.line, p.kind) for p in problems) == [(10, "unchecked"), (11, "hang")]


def test_the_app_and_the_core_print_only_what_eprintf_handles():
    calls, problems = check.check_paths()
    assert not problems, "\n".join(map(str, problems))
    files = {Path(c.file).name for c in calls}
    assert "clae_app_main.c" in files and len(calls) >= 2
    assert all(c.format is not None for c in calls)


def test_the_checker_runs_as_a_script():
    done = subprocess.run([sys.executable, str(CHECKER)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 problem(s)" in done.stdout


# --- against the firmware's own eprintf.c -------------------------------------------------

BASE = os.environ.get("CRAZYFLIE_BASE")
HARNESS = r"""
#include <stdio.h>
#include "eprintf.h"
static int put(int c) { return putchar(c); }
int main(int argc, char **argv) {
  (void)argc;
  eprintf(put, argv[1], 7, 7, 7, 7);
  return 0;
}
"""
# formats whose arguments are ints (the harness passes four 7s)
ORACLE = ["%.16s", "%.10f", "%-5d", "%+d", "% d", "%#x", "%*d", "100%", "%08.3", "%d",
          "%05x", "%.3d", "%%", "%c", "%5d", "%p", "%hd", "%u%x%X%i", "%4x"]


@pytest.mark.skipif(not BASE, reason="set CRAZYFLIE_BASE to a crazyflie-firmware checkout to "
                    "compare the checker with the firmware's eprintf.c")
@pytest.mark.skipif(shutil.which("gcc") is None, reason="no host gcc")
def test_the_checker_s_hangs_are_the_firmware_s(tmp_path):
    base = Path(BASE)
    source = base / "src" / "utils" / "src" / "eprintf.c"
    assert source.is_file(), f"{source} missing: CRAZYFLIE_BASE is not a firmware checkout"
    (tmp_path / "harness.c").write_text(HARNESS)
    exe = tmp_path / "harness"
    subprocess.run(["gcc", "-O1", "-w", f"-I{base / 'src' / 'utils' / 'interface'}",
                    str(tmp_path / "harness.c"), str(source), "-lm", "-o", str(exe)],
                   check=True)
    for fmt in ORACLE:
        try:
            subprocess.run([str(exe), fmt], capture_output=True, timeout=2)
            hung = False
        except subprocess.TimeoutExpired:
            hung = True
        assert hung == ("hang" in kinds(fmt)), fmt
