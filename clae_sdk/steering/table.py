"""The paper's results tables (a) velocity, (b) formation, (c) stealth: one row per
method, the behavior's metric columns, then CF, SR and goal distance, from
``clae eval --behavior ... --json`` result files (:func:`method_result`).

Rows come in the order of :data:`~clae_sdk.steering.method_specs.METHODS` (base,
fixed-scalar, linear-probe, multiplicative, clae); methods without a result are left out.
A result with a ``label`` (run files' ``eval.label``, e.g. the ablations' "gaussian
head") is a row of that name, after the rows of its method's plain result, in file order.
Columns are the behavior's metrics (in the order the results report them) followed by
``collision_free_rate``, ``success_rate`` and ``goal_distance``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from clae_sdk.atomic import atomic_write_text
from clae_sdk.errors import ClaeError
from clae_sdk.metrics import GENERAL_METRICS
from clae_sdk.steering.method_specs import METHODS

TABLE_LETTERS = {"velocity": "a", "formation": "b", "stealth": "c"}  # the paper's tables
TABLE_PREFIX = "table_"
GENERAL_COLUMNS = ("collision_free_rate", "success_rate", "goal_distance")
HEADERS = {
    "velocity_error": "velocity error (m/s)",
    "velocity_error_x": "x (m/s)",
    "velocity_error_y": "y (m/s)",
    "velocity_error_z": "z (m/s)",
    "formation_error": "formation error (m)",
    "neighbor_error": "E_nbr (m)",
    "radial_error": "E_rad (m)",
    "shape_error": "shape error (m)",
    "watchability": "Watchability",
    "exposure_rate": "exposed (share)",
    "camera_exposure": "cameras seeing a robot",
    "collision_free_rate": "CF (%)",
    "success_rate": "SR (%)",
    "goal_distance": "goal distance (m)",
}
PERCENT = {"collision_free_rate", "success_rate"}


def table_stem(behavior: str) -> str:
    """``table_a`` (velocity), ``table_b`` (formation), ``table_c`` (stealth), else
    ``table_<behavior>``."""
    return TABLE_PREFIX + TABLE_LETTERS.get(behavior, behavior)


def table_title(behavior: str) -> str:
    """``Table (b): formation``; a behavior outside the paper's tables: ``Table: name``."""
    letter = TABLE_LETTERS.get(behavior)
    return f"Table ({letter}): {behavior}" if letter else f"Table: {behavior}"


# the fields of a result that are not metrics (see ``method_result``)
RESULT_FIELDS = ("method", "label", "behavior", "scenario", "seed", "config")


def method_result(method: str, behavior: str, scenario: str, seed: int,
                  metrics: dict[str, float], config: dict[str, Any]) -> dict[str, Any]:
    """A result object: the metrics at the top level (as ``clae eval --json`` prints a
    policy's) and the method's settings under ``config``."""
    return {"method": method, "behavior": behavior, "scenario": scenario, "seed": seed,
            **metrics, "config": config}


def result_files(paths: Sequence[Path]) -> list[Path]:
    """JSON files named directly, plus every ``*.json`` in named directories (except a
    table written there before)."""
    files: list[Path] = []
    for path in map(Path, paths):
        if path.is_dir():
            files += sorted(p for p in path.glob("*.json") if not p.stem.startswith(TABLE_PREFIX))
        elif path.is_file():
            files.append(path)
        else:
            raise ClaeError(f"--table {path}: no such file or directory")
    if not files:
        raise ClaeError(f"--table: no result JSON files in {', '.join(map(str, paths))}")
    return files


def load_results(paths: Sequence[Path]) -> list[dict[str, Any]]:
    """One result per row: per method, or per ``label`` where a result has one (``clae eval
    --behavior B --method M --json`` objects)."""
    by_row: dict[str, tuple[Path, dict[str, Any]]] = {}
    for path in result_files(paths):
        try:
            result = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ClaeError(f"{path}: not a readable JSON result ({exc})") from exc
        method = result.get("method") if isinstance(result, dict) else None
        if method not in METHODS:
            raise ClaeError(f"{path}: field 'method' is {method!r}; accepted: "
                            f"{', '.join(METHODS)}")
        row = row_name(result)
        if row in by_row:
            raise ClaeError(f"two results for row {row!r}: {by_row[row][0]} and {path}")
        by_row[row] = (path, result)
    behaviors = {r.get("behavior") for _, r in by_row.values()}
    if len(behaviors) > 1:
        raise ClaeError(f"--table: results of different behaviors "
                        f"({', '.join(sorted(map(str, behaviors)))})")
    results = [r for _, r in by_row.values()]
    return sorted(results, key=lambda r: (METHODS.index(r["method"]), "label" in r))


def row_name(result: dict[str, Any]) -> str:
    """A result's row in a table: its ``label``, else its method."""
    return str(result.get("label") or result["method"])


def table_columns(results: Sequence[dict[str, Any]]) -> list[str]:
    """Behavior metric columns (every result's metric keys) then the general ones."""
    skip = set(GENERAL_METRICS) | set(RESULT_FIELDS)
    behavior: list[str] = []
    for result in results:
        behavior += [k for k in result if k not in skip and k not in behavior]
    return behavior + list(GENERAL_COLUMNS)


def table_rows(results: Sequence[dict[str, Any]]) -> tuple[list[str], list[dict[str, Any]]]:
    """The columns and one ``{"method": ..., column: value}`` row per result."""
    columns = table_columns(results)
    rows = [{"method": row_name(r), **{c: r.get(c) for c in columns}} for r in results]
    return columns, rows


def format_value(column: str, value: Any) -> str:
    """Percent with one decimal for CF / SR, three decimals otherwise, ``-`` if missing."""
    if value is None:
        return "-"
    return f"{100 * value:.1f}" if column in PERCENT else f"{value:.3f}"


def markdown(columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    """A GitHub-markdown table."""
    header = ["method", *(HEADERS.get(c, c) for c in columns)]
    lines = ["| " + " | ".join(header) + " |",
             "| " + " | ".join(["---"] + ["---:"] * len(columns)) + " |"]
    for row in rows:
        cells = [row["method"], *(format_value(c, row[c]) for c in columns)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_table(results: Sequence[dict[str, Any]], stem: Path) -> tuple[Path, Path]:
    """Write ``STEM.md`` and ``STEM.json`` (behavior, columns, rows)."""
    columns, rows = table_rows(results)
    md, js = stem.with_suffix(".md"), stem.with_suffix(".json")
    stem.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(md, markdown(columns, rows))
    behavior = results[0].get("behavior") if results else None
    atomic_write_text(js, json.dumps({"behavior": behavior, "columns": columns, "rows": rows},
                                     indent=2) + "\n")
    return md, js
