"""The tiny TOML writer: what it writes reads back to the same values."""

import math
import tomllib

import pytest

from clae_sdk.runfile.toml_writer import dump_tables, toml_value


@pytest.mark.parametrize("value", [True, False, 0, -3, 2_000_000, 0.1, 1e-5, 3e-4, 1e300,
                                   -0.0, "plain", 'quote " and \\ back', "tab\tnew\nline",
                                   "ctrl \x01 \x7f", "ünïcode ✓ 😀", [], [1, 2], ["a", "b"],
                                   [0.5, 2.0]])
def test_values_read_back_the_same(value):
    parsed = tomllib.loads(f"x = {toml_value(value)}\n")["x"]
    assert parsed == value and type(parsed) is type(value)


def test_non_finite_floats_and_unset_values():
    text = dump_tables({"t": {"a": math.inf, "b": None, "c": 1}}, {"t": {"b": "why"}})
    assert "# b is unset  # why" in text
    parsed = tomllib.loads(text)["t"]
    assert parsed == {"a": math.inf, "c": 1}
    assert math.isnan(tomllib.loads(f"x = {toml_value(math.nan)}")["x"])


def test_tables_in_order_with_a_header():
    text = dump_tables({"b": {"k": 1}, "a": {"k": 2}}, header="one\ntwo")
    assert text.startswith("# one\n# two\n\n[b]\nk = 1\n\n[a]\nk = 2\n")
    with pytest.raises(TypeError):
        toml_value({"nested": 1})
