"""The Cortex-M4 build: the core and the app compile with arm-none-eabi-gcc and the
Crazyflie's flags against the stub headers, fit the memory budget, use no double math and
no heap; on an emulated STM32F405 the core computes what the host build computes (its
block tanh is the scalar one bit for bit), and the cycle model (fw_cycles.py) on the
executed instructions stays within a regression bound. The bundle has the shipped velocity
shapes (layout-velocity-clae: k = 32 affine latents, error-preserving, a 96-unit actor every 5
steps)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from fw_bench import host_results, recorded_robots, write_inputs
from fw_cycles import LOWER, UPPER, disassemble, stall_cycles, step_cycles
from fw_target import (
    ARM_GCC,
    QEMU,
    build_bench,
    build_target,
    executed,
    have,
    measured_windows,
    parse_outputs,
    parse_tanh_check,
    run_qemu,
    sizes,
    symbol,
    undefined_symbols,
)

from clae_sdk.export import export_firmware
from clae_sdk.export.host import FIRMWARE

needs_arm = pytest.mark.skipif(not have(ARM_GCC), reason=(
    "arm-none-eabi-gcc missing: `make firmware-toolchain` installs Debian's "
    "gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm"))
needs_qemu = pytest.mark.skipif(not (have(ARM_GCC) and have(QEMU)), reason=(
    "qemu-system-arm or arm-none-eabi-gcc missing: `make firmware-toolchain` installs them"))
FLASH_BUDGET, RAM_BUDGET = 200 * 1024, 16 * 1024
NAME_LIMIT = 26  # the firmware asserts strlen(group) + strlen(name) + 2 <= 26
# a regression bound on the modeled amortised step (upper estimate), not the target
# of 60,000 cycles, which the model puts above it (docs/benchmarks.md): 113,014 for the
# shapes of the k = 32 velocity bundle, its 96-unit actor acting every 5 steps (88,264
# with a 64-unit actor every 10 steps, 73,265 with 16 latents, 66,641 with 8)
CYCLE_BOUND = 117_000
TARGET_BUNDLE = "layout-velocity-clae"


@pytest.fixture(scope="module")
def target(compile_bundle, tmp_path_factory):
    compiled = compile_bundle(TARGET_BUNDLE)
    tmp = tmp_path_factory.mktemp("target")
    export_firmware(compiled.path, tmp / "weights")
    return compiled, tmp, build_target(tmp / "weights", tmp / "build")


@needs_arm
def test_core_and_app_fit_the_crazyflie(target):
    _, _, objects = target
    core, app = sizes(objects["core"]), sizes(objects["app"])
    print(f"\ncore code {sizes(objects['code'])}, weights {sizes(objects['weights'])}, "
          f"app {app}")
    assert core.ram == 0  # every buffer of the core is the caller's
    assert core.flash + app.flash <= FLASH_BUDGET
    assert app.ram <= RAM_BUDGET


@needs_arm
def test_no_double_math_and_no_heap(target):
    _, _, objects = target
    used = undefined_symbols(objects["core"] + objects["app"])
    doubles = sorted(s for s in used if re.match(r"__aeabi_[dl]|__.*df\d|^(sin|cos|exp|log|"
                                                 r"pow|sqrt|tanh)$", s))
    assert not doubles, doubles
    assert not used & {"malloc", "calloc", "realloc", "free"}


def test_log_and_param_names_fit_the_firmware_limit():
    names = []
    for source in (FIRMWARE / "app" / "src").glob("*.c"):
        group = None
        for line in source.read_text().splitlines():
            start = re.match(r"(LOG|PARAM)_GROUP_START\((\w+)\)", line)
            add = re.match(r"(LOG|PARAM)_ADD\w*\(\w+, (\w+),", line)
            if start:
                group = start.group(2)
            elif add:
                names.append((group, add.group(2)))
    assert len(names) > 30
    too_long = [f"{g}.{n}" for g, n in names if len(g) + len(n) + 2 > NAME_LIMIT]
    assert not too_long


@needs_qemu
def test_emulated_cortex_m4_computes_what_the_host_computes(target):
    compiled, tmp, _ = target
    recorded = recorded_robots()
    write_inputs(tmp / "inputs", recorded)
    elf = build_bench(tmp / "weights", tmp / "inputs", tmp / "build")
    trace = tmp / "trace.log"
    text = run_qemu(elf, trace=trace)
    outputs = parse_outputs(text)
    expected = host_results(compiled.core, recorded)
    assert parse_tanh_check(text) == (1024, 0)  # the block tanh is the scalar one, bitwise
    assert len(outputs) == len(expected) == 16  # 8 robots: the actor's step, a held one
    errors = [float(np.abs(o["values"] - e).max()) for o, (e, _) in zip(outputs, expected,
                                                                          strict=True)]
    assert [o["steered"] for o in outputs] == [s for _, s in expected] == [1, 0] * 8
    assert all(o["flags"] & 0x61 == 0 for o in outputs)
    windows = measured_windows(executed(trace), symbol(elf, "clae_bench_mark"))
    table = disassemble(elf)
    header = (tmp / "weights" / "clae_weights.h").read_text()
    repeat = compiled.bundle.steer.action_repeat
    cost = {}
    for kind, steering in (("actor", True), ("held", False)):
        runs = windows[0::2] if steering else windows[1::2]
        stall = stall_cycles(header, steering)
        cost[kind] = (max(len(w) for w in runs), max(step_cycles(w, table, LOWER) for w in runs)
                      + stall, max(step_cycles(w, table, UPPER) for w in runs) + stall)
    amortised = [(cost["actor"][i] + (repeat - 1) * cost["held"][i]) / repeat for i in (1, 2)]
    print(f"\nCortex-M4 vs host: max abs {max(errors):.3g}; per step (instructions, modeled "
          f"cycles lower, upper): {cost}; amortised over {repeat}: {amortised}")
    assert max(errors) < 1e-5
    assert len(windows) == 16
    assert amortised[1] <= CYCLE_BOUND


@needs_qemu
@pytest.mark.parametrize("name,scenario", [("random-formation-errpres", "square_to_square"),
                                           ("random-stealth-errpres", "cameras")])
def test_emulated_cortex_m4_runs_the_formation_and_camera_heads(compile_bundle, tmp_path,
                                                                 name, scenario):
    """The benchmark of a formation bundle (teammates with P2P groups) and a stealth bundle
    (the scenario's cameras) on the emulated Cortex-M4 against the host build, within 1e-5:
    the heads come out bit for bit, but the Beta head's log1pf is the C library's (newlib
    on the target, glibc on the host), which can differ by an ulp."""
    compiled = compile_bundle(name)
    export_firmware(compiled.path, tmp_path / "weights")
    recorded = recorded_robots(scenario=scenario)
    write_inputs(tmp_path / "inputs", recorded)
    elf = build_bench(tmp_path / "weights", tmp_path / "inputs", tmp_path / "build")
    outputs = parse_outputs(run_qemu(elf))
    expected = host_results(compiled.core, recorded)
    assert len(outputs) == len(expected) == 16
    errors = [float(np.abs(o["values"] - e).max()) for o, (e, _) in zip(outputs, expected,
                                                                          strict=True)]
    print(f"\n{name}: Cortex-M4 vs host, max abs {max(errors):.3g}")
    assert [o["steered"] for o in outputs] == [s for _, s in expected] == [1, 0] * 8
    assert all(o["flags"] & 0x161 == 0 for o in outputs)  # no fallback, 3 teammates each
    assert max(errors) < 1e-5
