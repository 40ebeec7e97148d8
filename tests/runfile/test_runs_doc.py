"""docs/runs.md lists every run-file field with its default (generated, so it cannot drift)."""

from clae_sdk.runfile.docs import RUNS_DOC, current_block, reference
from clae_sdk.runfile.schema import SECTIONS, basis_fields
from clae_sdk.runfile.toml_writer import toml_value


def test_the_field_reference_is_current():
    assert current_block(RUNS_DOC.read_text()) == reference(), \
        "docs/runs.md is out of date: run 'python -m clae_sdk.runfile.docs --write'"


def test_every_field_and_its_default_is_listed():
    block = current_block(RUNS_DOC.read_text())
    for name, spec in SECTIONS.items():
        assert f"### `[{name}]`" in block
        for field in spec.fields:
            rows = [r for r in block.splitlines() if r.startswith(f"| `{field.name}` |")]
            assert rows, (name, field.name)
            if field.default not in (None, "", []):
                assert any(f"`{toml_value(field.default)}`" in r for r in rows), field.name
    for field in basis_fields("topk"):
        assert f"| `{field.name}` |" in block


def test_the_cli_and_architecture_pages_mention_the_commands():
    docs = RUNS_DOC.parent
    cli = (docs / "cli.md").read_text()
    assert "| `clae run RUN.toml" in cli and "| `clae reproduce" in cli
    assert "clae_sdk/runfile/" in (docs / "architecture.md").read_text()
