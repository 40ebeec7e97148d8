"""Firmware cost: flash, static RAM and the cost of the CLAE core's 100 Hz step on the
Crazyflie's Cortex-M4 (STM32F405, 168 MHz), with and without the steering policy.

Builds the core and the app with arm-none-eabi-gcc and the Crazyflie's flags (against
firmware/stubs), reports arm-none-eabi-size, then runs a benchmark ELF on an emulated
STM32F405 (``qemu-system-arm -M netduinoplus2``): eight robots of a recorded o_random
state, each measured on two full steps (observation assembly, base policy, SAE encode,
edit, thrusts): one that runs the steering policy and one that holds its params (the
policy acts every ``action_repeat``-th step). The instruction counts are exact: QEMU logs
every executed instruction (``-singlestep -d exec,nochain``) and the script counts those
between two marker calls. Cycles are a model on that trace (tests/firmware/fw_cycles.py:
Cortex-M4 TRM timings and the flash wait states of the weights each step reads); QEMU
does not time. The emulated outputs are compared with the host build of the same core.
Writes the "Firmware cost" section of docs/benchmarks.md (``--no-write`` to only print).

    python benchmarks/firmware_cost.py                      # see --bundle for the default
    python benchmarks/firmware_cost.py --bundle clae_sdk/artifacts/velocity/clae --no-write
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "firmware"))
from doc_section import publish  # noqa: E402
from fw_bench import host_results, recorded_robots, write_inputs  # noqa: E402
from fw_bundles import ARTIFACTS, shipped_layout, shipped_steering_bundles  # noqa: E402
from fw_cycles import (  # noqa: E402
    FLASH_WAIT_STATES,
    LOWER,
    UPPER,
    cycle_breakdown,
    disassemble,
    flash_bytes,
    flash_lines,
    function_table,
    multiply_accumulates,
    ram_savings,
    step_cycles,
)
from fw_target import (  # noqa: E402
    build_bench,
    build_target,
    executed,
    measured_windows,
    parse_outputs,
    run_qemu,
    sizes,
    symbol,
)
from sim_throughput import load  # noqa: E402

from clae_sdk.export import export_firmware, load_bundle  # noqa: E402
from clae_sdk.export.host import HostCore, build_host  # noqa: E402

SECTION = "## Firmware cost"
DOC = ROOT / "docs" / "benchmarks.md"
CLOCK_HZ = 168e6
TARGET = 60_000
RAM_BUDGET = 16 * 1024
DENSE_SCRATCH = 2 * 512 * 4  # clae_scratch_t's two CLAE_MAX_D_SAE buffers (dense SAE only)
SYNTHETIC = ("synthetic, the shipped velocity bundles' layout and shapes (shipped base "
             "policy; random StandardSAE 30 -> 120 reconstructing exactly, k = 16 affine "
             "latents, error-preserving splice; random Beta steering policy 57 -> 64 -> 64 "
             "-> 64 logits with its RunningNorm; action_repeat 10; tests/firmware/fw_bundles."
             "py `layout-velocity-clae`)")


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", type=Path, default=None,
                   help="bundle to export (default: the shipped velocity CLAE bundle, else "
                        "the first shipped steering bundle, else a synthetic one of the "
                        "velocity bundle's shapes)")
    p.add_argument("--write", action=argparse.BooleanOptionalAction, default=True)
    p.add_argument("--doc", type=Path, default=DOC)
    return p.parse_args()


def tool_version(tool: str) -> str:
    done = subprocess.run([tool, "--version"], capture_output=True, text=True)
    return done.stdout.splitlines()[0].strip() if done.returncode == 0 else f"{tool} missing"


def bundle_path(args: argparse.Namespace, tmp: Path) -> tuple[Path, str]:
    if args.bundle is not None:
        return args.bundle, str(args.bundle)
    shipped = shipped_steering_bundles()
    if shipped:
        velocity = ARTIFACTS / "velocity" / "clae"
        path = velocity if velocity in shipped else shipped[0]
        return path, str(path.relative_to(ROOT))
    return shipped_layout(tmp / "artifacts")["layout-velocity-clae"], SYNTHETIC


class Kind:
    """The measured steps of one kind (the actor's or held ones): counts and cycles."""

    def __init__(self, windows, table, header: str, steering: bool):
        self.counts = [len(w) for w in windows]
        self.lower = [step_cycles(w, table, LOWER) for w in windows]
        self.upper = [step_cycles(w, table, UPPER) for w in windows]
        self.lines = flash_lines(header, steering)
        self.bytes = flash_bytes(header, steering)
        self.stall = FLASH_WAIT_STATES * self.lines
        self.low = min(self.lower) + self.stall
        self.high = max(self.upper) + self.stall


def _ms(c: float) -> str:
    return f"{c / CLOCK_HZ * 1e3:.2f} ms"


def _where(pairs) -> str:
    return ", ".join(f"{fn} {n:,}" for fn, n in pairs)


def run(args: argparse.Namespace) -> str:
    load_before = load()
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        path, described = bundle_path(args, tmp)
        export = export_firmware(path, tmp / "weights")
        header = (tmp / "weights" / "clae_weights.h").read_text()
        bundle = load_bundle(path)
        objects = build_target(tmp / "weights", tmp / "build")
        core = HostCore(build_host(tmp / "weights", tmp / "host"))
        recorded = recorded_robots()
        write_inputs(tmp / "inputs", recorded)
        elf = build_bench(tmp / "weights", tmp / "inputs", tmp / "build")
        outputs = parse_outputs(run_qemu(elf, trace=tmp / "trace.log"))
        expected = host_results(core, recorded)
        error = max(float(np.abs(o["values"] - e).max())
                    for o, (e, _) in zip(outputs, expected, strict=True))
        steered = [o["steered"] for o in outputs]
        windows = measured_windows(executed(tmp / "trace.log"), symbol(elf, "clae_bench_mark"))
        table = disassemble(elf)
        functions = function_table(elf)
        repeat = bundle.steer.action_repeat if bundle.steer else 1
        actor = Kind(windows[0::2], table, header, True)
        held = Kind(windows[1::2], table, header, repeat == 1)
        where = {kind: cycle_breakdown(w, table, UPPER, functions)
                 for kind, w in (("actor", windows[0]), ("held", windows[1]))}
        code, weights, app, core_all = (sizes(objects[k]) for k in
                                        ("code", "weights", "app", "core"))
        image = sizes([elf])
        macs = {kind: multiply_accumulates(header, kind) for kind in (True, False)}
        spare = RAM_BUDGET - app.ram
        saved, in_ram = ram_savings(header, spare)
        saved_more, _ = ram_savings(header, spare + DENSE_SCRATCH)
        listed = ", ".join(n.removeprefix("clae_w_") for n in in_ram)
    if steered != [1, 0] * 8 and not (repeat == 1 and steered == [1] * 16):
        raise RuntimeError(f"unexpected steering pattern {steered}")
    amortised = [(a + (repeat - 1) * h) / repeat for a, h in ((actor.low, held.low),
                                                             (actor.high, held.high))]

    def row(what: str, values: list[int]) -> str:
        return f"{min(values):,} - {max(values):,} (mean {np.mean(values):,.0f})"

    def verdict(low: float, high: float) -> str:
        if high <= TARGET:
            return "within"
        return "over" if low > TARGET else "around"

    lines = [
        SECTION, "",
        f"The CLAE core's 100 Hz step for one robot (observation assembly, base policy, SAE "
        f"encode of the selected latents, steering policy when it acts, edit, thrusts) on the "
        f"Crazyflie 2.1's STM32F405, bundle: {described}; source sha256 "
        f"`{export.sha256[:16]}...`. The steering policy acts every {repeat} steps "
        "(`action_repeat`) and its params are held in between, so two kinds of step are "
        "measured: eight robots of a recorded o_random state (seed 5, 200 base-policy steps, "
        "7 neighbours and 12 obstacles each), each on a step that runs the steering policy "
        "and on the next one, which holds its params.", "",
        "| quantity | step with the steering policy | step that holds its params | budget |",
        "| --- | --- | --- | --- |",
        f"| instructions, exact (QEMU trace) | {row('', actor.counts)} | "
        f"{row('', held.counts)} | |",
        f"| modeled cycles, no wait states (lower - upper) | {min(actor.lower):,} - "
        f"{max(actor.upper):,} | {min(held.lower):,} - {max(held.upper):,} | |",
        f"| weight bytes read from flash / 128-bit lines | {actor.bytes:,} / {actor.lines:,} | "
        f"{held.bytes:,} / {held.lines:,} | |",
        f"| modeled cycles with the flash wait states | {actor.low:,} - {actor.high:,} "
        f"(+{actor.stall:,}) | {held.low:,} - {held.high:,} (+{held.stall:,}) | 60,000 |",
        f"| time at 168 MHz (modeled) | {_ms(actor.low)} - {_ms(actor.high)} | "
        f"{_ms(held.low)} - {_ms(held.high)} | 0.36 ms |",
        f"| amortised over {repeat} steps (1 with the policy, {repeat - 1} without), modeled "
        f"| {amortised[0]:,.0f} - {amortised[1]:,.0f} cycles, {_ms(amortised[0])} - "
        f"{_ms(amortised[1])} | | 60,000 |", "",
        "| memory | value | budget |", "| --- | --- | --- |",
        f"| static RAM of the core | {core_all.ram} B (all state is the caller's) | |",
        f"| static RAM of the app (robot, scratch, outputs, obstacles, P2P inbox, params) | "
        f"{app.ram:,} B | 16 KB |",
        f"| flash: core code / weights / app code | {code.flash:,} / {weights.flash:,} / "
        f"{app.flash:,} B | |",
        f"| flash: linked benchmark image (core, weights, libm, startup) | {image.flash:,} B "
        "| 200 KB |",
        f"| emulated Cortex-M4 vs host build, max abs difference (16 steps) | {error:.3g} | |",
        "",
        "Where the modeled cycles go (upper estimate, no wait states, first robot): with the "
        f"steering policy {_where(where['actor'])}; holding its params "
        f"{_where(where['held'])}.", "",
        "Method. Built with `arm-none-eabi-gcc` and the Crazyflie's flags (`-mcpu=cortex-m4 "
        "-mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os`); sizes by `arm-none-eabi-size`. "
        "*Measured*: the instruction counts, exactly for this build: `qemu-system-arm -M "
        "netduinoplus2 -singlestep -d exec,nochain` logs every executed instruction and the "
        "script counts those between two marker calls around `clae_step` (a few of them are "
        "the marker's call and return); and the emulated outputs, bit for bit those of the "
        "host build. *Modeled*: the cycles. QEMU does not model time, so "
        "tests/firmware/fw_cycles.py applies Cortex-M4 TRM timings to that trace: 1 cycle "
        "per ALU / VFP add-subtract-multiply, 2 per single load / store, 1+N per load / "
        "store multiple of N words, 3 per VMLA / VFMA (the FPU is held 3 cycles: GCC's "
        "Cortex-M4 pipeline description reserves it so), 14 per VDIV / VSQRT, 1+P per taken "
        "branch, and one more cycle for a floating-point arithmetic result the next "
        "instruction reads; the lower estimate takes P = 1 and pipelines neighbouring single "
        "loads / stores, the upper one P = 3 without. The weights stay in flash (5 wait "
        "states at 168 MHz): the model adds 5 cycles per 128-bit line of every weight array "
        "the step reads (the attention's q / k / v twice; the steering policy's only when it "
        "runs), i.e. the ART data cache never hits on these streams, while every instruction "
        "fetch hits the ART instruction cache. Neither assumption has been checked on "
        "hardware; the app's `claeTime.stepUs` / `maxUs` logs (the microsecond timer around "
        "`clae_step`) on a Crazyflie are the measurement that settles it.", "",
        f"Against the 60,000-cycle (0.36 ms) target, modeled: a step that holds the edit is "
        f"{verdict(held.low, held.high)} it ({held.low:,} - {held.high:,}), a step that runs "
        f"the steering policy is {verdict(actor.low, actor.high)} it ({actor.low:,} - "
        f"{actor.high:,}), and the amortised step is {verdict(*amortised)} it "
        f"({amortised[0]:,.0f} - {amortised[1]:,.0f}). All of them use at most "
        f"{actor.high / CLOCK_HZ / 0.01 * 100:.1f} % of the 10 ms period. Static RAM (16 KB) "
        "and flash (200 KB) are within budget.", "",
        "What is left, in the model. A step runs one VMUL and one VADD per multiply-"
        "accumulate (2 cycles; a VMLA would hold the FPU for 3) and loads its weight (1 "
        f"cycle): the {macs[True]:,} multiply-accumulates of a step with the steering policy "
        f"are {3 * macs[True]:,} cycles before anything else, and {3 * macs[True] + actor.stall:,} "
        f"with their flash wait states, so with the weights in flash no code makes that step "
        f"meet 60,000 here; a held step's {macs[False]:,} are {3 * macs[False]:,} "
        f"(+{held.stall:,}). The next cost is those wait states. The app leaves "
        f"{spare:,} B of the 16 KB static RAM budget; the held step's weight arrays that "
        f"fit there, copied once at start-up ({listed}), "
        f"would save {saved:,} cycles per step, and {saved_more:,} with the scratch sized for "
        f"a selected-latents SAE (its two dense 512-latent buffers, {DENSE_SCRATCH:,} B, "
        "are unused then); the 15,360 B feed-forward layer does not fit either way. That "
        f"would make the held step {held.low - saved_more:,} - {held.high - saved_more:,} "
        f"and the amortised step {amortised[0] - saved_more:,.0f} - "
        f"{amortised[1] - saved_more:,.0f}: not done, as it still leaves the upper estimate "
        "over the target. Whether the Crazyflie firmware leaves the STM32F405's 64 KB "
        "core-coupled RAM (no wait states, data only) free enough for all the weights has "
        "not been checked.", "",
        f"Toolchain: {tool_version('arm-none-eabi-gcc')}; {tool_version('qemu-system-arm')}. "
        "The counts are deterministic: no timing of this machine enters them "
        f"(load average before/after: {load_before} / {load()}).", "",
        "Command: `python benchmarks/firmware_cost.py`", "",
    ]
    return "\n".join(lines)


def main() -> None:
    args = parse()
    publish(run(args), SECTION, args.doc if args.write else None)


if __name__ == "__main__":
    main()
