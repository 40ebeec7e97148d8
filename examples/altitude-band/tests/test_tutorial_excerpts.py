"""docs/plugins.md quotes this plugin: every python and toml excerpt of its tutorial
section must be a verbatim part of one of the plugin's files."""

import re
from pathlib import Path

PLUGIN = Path(__file__).resolve().parents[1]
DOC = PLUGIN.parents[1] / "docs" / "plugins.md"
SECTION = "## A complete minimal plugin"


def _excerpts() -> list[tuple[str, str]]:
    text = DOC.read_text()
    start = text.index(SECTION)
    section = text[start:text.index("\n## ", start + len(SECTION))]
    return re.findall(r"```(python|toml)\n(.*?)```", section, flags=re.S)


def test_every_excerpt_is_in_a_plugin_file():
    sources = {p: p.read_text() for p in [*PLUGIN.glob("clae_altitude_band/*.py"),
                                          *PLUGIN.glob("*.toml")]}
    excerpts = _excerpts()
    assert len(excerpts) >= 8  # pyproject, band.py, the behavior's pieces, hooks, run file
    missing = [body for _, body in excerpts
               if not any(body in source for source in sources.values())]
    assert not missing, "excerpts of docs/plugins.md not found verbatim:\n" + "\n---\n".join(
        missing)
