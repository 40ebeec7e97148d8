"""The real firmware build: `make -C firmware cf2 CRAZYFLIE_BASE=DIR WEIGHTS=DIR`, from any
directory, builds crazyflie-firmware with the out-of-tree app and links cf2.bin with no
warning under the firmware's own flags (-Wall -Wdouble-promotion -Werror ...).

The full build runs when the environment variable CRAZYFLIE_BASE names a checkout with its
submodules (firmware/README.md, "On the Crazyflie"); its error messages are checked
without one."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from clae_sdk.export import export_firmware
from clae_sdk.export.host import FIRMWARE
from clae_sdk.policies.checkpoint import SHIPPED_DIR

BASE = os.environ.get("CRAZYFLIE_BASE")
APP = FIRMWARE / "app"
BUNDLE = SHIPPED_DIR.parent / "velocity" / "clae"  # the shipped velocity CLAE bundle
SYMBOLS = ("appMain", "controllerOutOfTree", "controllerOutOfTreeInit", "clae_step",
           "clae_model")


def make_cf2(cwd: Path, timeout: float = 120, **variables: str | Path):
    env = {k: v for k, v in os.environ.items() if k not in ("CRAZYFLIE_BASE", "WEIGHTS")}
    args = ["make", "-C", str(FIRMWARE), "cf2", *(f"{k}={v}" for k, v in variables.items())]
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_cf2_without_a_checkout_says_what_is_missing(tmp_path):
    done = make_cf2(tmp_path)
    assert done.returncode != 0 and "set CRAZYFLIE_BASE" in done.stdout + done.stderr
    done = make_cf2(tmp_path, CRAZYFLIE_BASE=tmp_path / "nowhere")
    assert done.returncode != 0
    assert "is not a crazyflie-firmware checkout" in done.stdout + done.stderr


def test_cf2_without_weights_or_submodules_says_what_is_missing(tmp_path):
    fake = tmp_path / "crazyflie-firmware"
    (fake / "tools" / "make").mkdir(parents=True)
    (fake / "tools" / "make" / "oot.mk").write_text("")
    done = make_cf2(tmp_path, CRAZYFLIE_BASE=fake, WEIGHTS=tmp_path / "weights")
    assert done.returncode != 0
    assert f"{tmp_path / 'weights'}/clae_weights.h is missing" in done.stdout + done.stderr
    assert "clae export firmware" in done.stdout + done.stderr
    (tmp_path / "weights").mkdir()
    (tmp_path / "weights" / "clae_weights.h").write_text("")
    done = make_cf2(tmp_path, CRAZYFLIE_BASE=fake, WEIGHTS=tmp_path / "weights")
    assert done.returncode != 0
    assert "has no submodules" in done.stdout + done.stderr
    assert "git submodule update --init" in done.stdout + done.stderr


def _app_objects() -> list[Path]:
    return [p for pattern in ("*.o", ".*.cmd", ".*.o.d") for d in (APP, APP / "src")
            for p in d.glob(pattern)]


@pytest.mark.skipif(not BASE, reason=(
    "CRAZYFLIE_BASE is not set: the real build needs a crazyflie-firmware checkout with its "
    "submodules (firmware/README.md, 'On the Crazyflie')"))
@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None,
                    reason="arm-none-eabi-gcc missing: `make firmware-toolchain`")
def test_the_real_firmware_builds_and_links_without_a_warning(tmp_path):
    # a fixed weights directory: the firmware objects do not depend on it, the app's do
    weights = APP / "build" / "clae-test-weights"
    export_firmware(BUNDLE, weights)
    for stale in _app_objects():  # the app compiles again, so its warnings would show
        stale.unlink()
    done = make_cf2(tmp_path, timeout=3000, CRAZYFLIE_BASE=Path(BASE).resolve(),
                    WEIGHTS=weights)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-6000:]
    warnings = [line for line in log.splitlines() if re.search(r"\bwarning\b", line, re.I)]
    assert not warnings, "\n".join(warnings)
    for source in sorted((APP / "src").glob("*.c")):  # every app unit was compiled
        assert f"{source.with_suffix('.o')}" in log, source.name
    elf, binary = APP / "build" / "cf2.elf", APP / "build" / "cf2.bin"
    assert binary.is_file() and binary.stat().st_size > 0
    nm = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True,
                        check=True).stdout
    defined = {line.split()[-1] for line in nm.splitlines() if len(line.split()) == 3}
    assert set(SYMBOLS) <= defined
    usage = re.findall(r"^(Flash|RAM|CCM)\s*\|\s*(\d+)/(\d+)", log, re.M)
    assert [u[0] for u in usage] == ["Flash", "RAM", "CCM"]
    assert all(int(used) <= int(size) for _, used, size in usage)
    print(f"\ncf2.bin {binary.stat().st_size} B; " + ", ".join(
        f"{name} {used}/{size}" for name, used, size in usage))
