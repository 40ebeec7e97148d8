"""Mutation score of the numeric core (``make mutants``).

mutmut writes one small bug at a time into the modules that
``benchmarks/mutation/pyproject.toml`` lists (edits, probe, SAE, PPO's loss and GAE, the
action heads, the simulator's step and contacts, the reward template, the behaviors'
rewards and metrics) and runs the fast tests that reach the mutated function. A mutant the
tests fail on is killed; one they pass survives. Survivors that change nothing observable
are listed, with the reason, in ``benchmarks/mutation/equivalent.toml``; the score is the
share of the other mutants that were killed.

The plugins' packages sit in ``plugins/<dist>/<package>``, where mutmut (which imports the
mutated code from ``mutants/``) cannot reach them, so the run happens in a staging tree,
``build/mutation/``: clae_sdk, the behaviors' packages and the tests side by side.

Writes the score, the per-module counts, every non-equivalent survivor and every
equivalent mutant to the "Mutation score" section of docs/benchmarks.md.

    python benchmarks/mutation_score.py [--jobs 2] [--resume] [--report] [--no-doc]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from doc_section import DOC, publish  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = ROOT / "benchmarks" / "mutation"
STAGE = ROOT / "build" / "mutation"
HEADING = "## Mutation score"
# the behaviors whose packages are mutated: plugins/<dist>/<package>
PLUGIN_PACKAGES = {"clae_velocity": "clae-velocity", "clae_formation": "clae-formation",
                   "clae_stealth": "clae-stealth"}
DETECTED = ("killed", "timeout")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")


@dataclass
class Mutant:
    name: str
    path: str
    status: str
    diff: str = ""

    @property
    def function(self) -> str:
        """The mutated function as ``Class.method`` or ``function``."""
        mangled = self.name[len(module_of(self.path)) + 1:].rsplit("__mutmut_", 1)[0]
        if mangled.startswith("x_"):
            return mangled[2:]
        return ".".join(part for part in mangled[1:].split("ǁ") if part)

    @property
    def changed(self) -> list[str]:
        """The diff's lines that the mutant changed, ``-`` then ``+``, stripped."""
        return [line[0] + " " + line[1:].strip() for line in self.diff.splitlines()
                if line[:1] in "+-" and not line.startswith(("+++", "---"))]


def module_of(path: str) -> str:
    return path.removesuffix(".py").replace("/", ".")


def stage() -> None:
    """Lay out ``build/mutation/``: the packages, the tests and mutmut's settings."""
    for name in ("clae_sdk", "tests"):
        target = STAGE / name
        shutil.rmtree(target, ignore_errors=True)
        shutil.copytree(ROOT / name, target, ignore=IGNORE)
    for package, dist in PLUGIN_PACKAGES.items():
        shutil.rmtree(STAGE / package, ignore_errors=True)
        shutil.copytree(ROOT / "plugins" / dist / package, STAGE / package, ignore=IGNORE)
        shutil.copytree(ROOT / "plugins" / dist / "tests", STAGE / "tests" / "plugins" / package,
                        ignore=IGNORE)
    shutil.copy2(ROOT / "conftest.py", STAGE / "conftest.py")
    shutil.copy2(CONFIG_DIR / "pyproject.toml", STAGE / "pyproject.toml")


def run_mutmut(jobs: int) -> float:
    """``mutmut run`` in the staging tree; returns its wall time (s)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    mutmut = Path(sys.executable).with_name("mutmut")
    start = time.time()
    done = subprocess.run([str(mutmut), "run", "--max-children", str(jobs)], cwd=STAGE, env=env)
    if done.returncode != 0:
        sys.exit(f"mutmut run failed (exit {done.returncode}); its output is above")
    return time.time() - start


def collect() -> list[Mutant]:
    """Every mutant with its status, and the diff of each one not detected."""
    os.chdir(STAGE)
    from mutmut.mutation.data import SourceFileMutationData
    from mutmut.mutation.diff_apply import get_diff_for_mutant
    from mutmut.stats import status_by_exit_code
    from mutmut.utils.file_utils import walk_mutatable_files

    mutants = []
    for path in walk_mutatable_files():
        data = SourceFileMutationData(path=path)
        data.load()
        for name, code in data.exit_code_by_key.items():
            mutant = Mutant(name, str(path), status_by_exit_code[code])
            if mutant.status not in DETECTED:
                mutant.diff = get_diff_for_mutant(name, path=path)
            mutants.append(mutant)
    os.chdir(ROOT)
    return mutants


def load_equivalents() -> list[dict[str, str]]:
    """``[[equivalent]]`` entries: ``path``, ``function``, ``change`` (the mutated line as
    the mutant has it, stripped) and ``reason``."""
    data = tomllib.loads((CONFIG_DIR / "equivalent.toml").read_text())
    entries = data.get("equivalent", [])
    for i, entry in enumerate(entries):
        missing = [k for k in ("path", "function", "change", "reason") if not entry.get(k)]
        if missing:
            sys.exit(f"{CONFIG_DIR / 'equivalent.toml'}: entry {i + 1} lacks {', '.join(missing)}")
    return entries


def match(mutant: Mutant, entries: list[dict[str, str]]) -> dict[str, str] | None:
    added = [line[2:] for line in mutant.changed if line.startswith("+")]
    for entry in entries:
        if (entry["path"] == mutant.path and entry["function"] == mutant.function
                and entry["change"].strip() in added):
            return entry
    return None


def report(mutants: list[Mutant], entries: list[dict[str, str]], wall: float,
           jobs: int) -> tuple[str, float]:
    """The section's Markdown and the score (killed share of the non-equivalent)."""
    equivalent = {m.name: e for m in mutants if m.status not in DETECTED
                  if (e := match(m, entries)) is not None}
    rows, totals = [], Counter()
    for path in sorted({m.path for m in mutants}):
        mine = [m for m in mutants if m.path == path]
        counts = Counter("equivalent" if m.name in equivalent else
                         "detected" if m.status in DETECTED else "undetected" for m in mine)
        totals.update(counts)
        scored = counts["detected"] + counts["undetected"]
        rows.append(f"| `{path}` | {len(mine)} | {counts['detected']} | {counts['equivalent']} "
                    f"| {counts['undetected']} | {100 * counts['detected'] / max(scored, 1):.1f} |")
    scored = totals["detected"] + totals["undetected"]
    score = 100 * totals["detected"] / max(scored, 1)
    statuses = Counter(m.status for m in mutants)
    lines = [
        HEADING, "",
        "mutmut 3 writes one small bug at a time into the numeric core (edits, probe, SAE, "
        "PPO's loss and GAE, the action heads, the simulator's step and contacts, the reward "
        "template and general metrics, the behaviors' task rewards, probe metrics and evaluation "
        "metrics; the list is "
        "`benchmarks/mutation/pyproject.toml`) and runs the fast tests that reach the mutated "
        "function. Killed: a test failed (or timed out). Equivalent: a survivor that changes "
        "nothing observable, listed with its reason in `benchmarks/mutation/equivalent.toml`. "
        "Score: killed / (all - equivalent). An error's wording is not mutated "
        "(`raise` statements; the conditions that raise are).", "",
        f"**Score: {score:.1f} %** ({totals['detected']} killed of {scored} non-equivalent "
        f"mutants; {totals['equivalent']} equivalent; {len(mutants)} in all). "
        f"Statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())) + ".", "",
        "| module | mutants | killed | equivalent | survived | score (%) |",
        "| --- | ---: | ---: | ---: | ---: | ---: |", *rows, "",
        f"Wall time {wall / 60:.1f} min with {jobs} worker(s) on "
        f"{platform.machine()}, nproc {os.cpu_count()}, Python {platform.python_version()}.", "",
    ]
    undetected = [m for m in mutants if m.status not in DETECTED and m.name not in equivalent]
    lines += ["### Surviving mutants", ""]
    lines += [f"- `{m.path}` `{m.function}` ({m.status}): "
              + "; ".join(f"`{c}`" for c in m.changed) for m in undetected] or ["None."]
    lines += ["", "### Equivalent mutants", ""]
    lines += [f"- `{m.path}` `{m.function}`: `{equivalent[m.name]['change'].strip()}`: "
              f"{equivalent[m.name]['reason']}" for m in mutants if m.name in equivalent] \
        or ["None."]
    used = [id(e) for e in equivalent.values()]
    stale = [e for e in entries if id(e) not in used]
    if stale:
        lines += ["", "### Equivalent entries that matched no survivor", "",
                  "The code changed or a test now kills them: remove them from "
                  "`benchmarks/mutation/equivalent.toml`.", ""]
        lines += [f"- `{e['path']}` `{e['function']}`: `{e['change'].strip()}`" for e in stale]
    lines += ["", "Command: `make mutants` (`python benchmarks/mutation_score.py --jobs "
              f"{jobs}`)", ""]
    return "\n".join(lines), score


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="mutants tested at once (default: one per core)")
    parser.add_argument("--resume", action="store_true",
                        help="keep build/mutation/mutants and its results: mutmut then tests "
                             "only the mutants of functions that changed")
    parser.add_argument("--report", action="store_true",
                        help="only rewrite the section from the last run's results (after an "
                             "edit of equivalent.toml)")
    parser.add_argument("--no-doc", action="store_true", help="print, do not write the doc")
    args = parser.parse_args()
    wall_file = STAGE / "wall_seconds.json"
    if args.report:
        if not wall_file.is_file():
            sys.exit(f"{wall_file}: no finished run to report on; run without --report first")
        wall = json.loads(wall_file.read_text())["seconds"]
    else:
        if not args.resume:
            shutil.rmtree(STAGE, ignore_errors=True)
        STAGE.mkdir(parents=True, exist_ok=True)
        stage()
        wall = run_mutmut(args.jobs)
        wall_file.write_text(json.dumps({"seconds": wall}) + "\n")
    section, score = report(collect(), load_equivalents(), wall, args.jobs)
    publish(section, HEADING, None if args.no_doc else DOC)
    print(f"mutation score {score:.1f} %")


if __name__ == "__main__":
    main()
