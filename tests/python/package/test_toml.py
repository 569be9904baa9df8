"""Spec dicts and `set` values as the TOML the command line reads: what is
written reads back (Python's own TOML reader) as the same values."""

from __future__ import annotations

import math
import tomllib
from typing import Any

import numpy as np
import pytest

from gaitsweep import _toml


def reads_back(text: str) -> Any:
    return tomllib.loads(f"v = {text}")["v"]


@pytest.mark.parametrize(
    "value",
    [0.1 + 0.2, 1e-5, 1e300, 5e-324, -0.0, 3, -7, 123456789012345678, True, False, "classic-split", 'a"b\\c\n\x01é',
     [1e-4, 2e-4], [[1, 2], [3.5]], {"logspace": [1e-5, 1e-4, 3]}, {"k k": {"j": [True]}}, []],
)  # fmt: skip
def test_a_value_reads_back_as_itself(value: Any) -> None:
    got = reads_back(_toml.value(value, "v"))
    assert got == value and type(got) is type(value)


def test_floats_are_written_to_round_trip_and_infinities_as_toml_writes_them() -> None:
    assert _toml.value(0.1 + 0.2, "v") == "0.30000000000000004"
    assert _toml.value(float("inf"), "v") == "inf" and _toml.value(-float("inf"), "v") == "-inf"
    assert math.isnan(reads_back(_toml.value(float("nan"), "v")))
    assert _toml.value(np.float64(2e-4), "v") == "0.0002"
    assert _toml.value(np.int64(3), "v") == "3" and _toml.value(np.bool_(True), "v") == "true"
    assert _toml.value(np.array([1e-4, 2e-4]), "v") == "[0.0001, 0.0002]"


def test_set_becomes_the_commands_assignments() -> None:
    assert _toml.assignments({"replicates": 2, "learner.learning_rate": 5e-4, "base.protocol": "gradual-split"}) == [
        "replicates=2",
        "learner.learning_rate=0.0005",
        'base.protocol="gradual-split"',
    ]
    assert _toml.assignments(None) == []
    with pytest.raises(TypeError, match=r"set\['x'\]: NoneType None has no TOML form"):
        _toml.assignments({"x": None})


def test_a_spec_dict_is_a_spec_file() -> None:
    spec = {
        "name": "quick",
        "replicates": 4,
        "base": {"preset": "reference", "protocol": "classic-split"},
        "set": {"learner.memory_length": 30},
        "grid": {"learner.learning_rate": {"logspace": [1e-5, 1e-4, 3]}, "learner.exploration_std": [1e-4, 2e-4]},
        "zip": [{"noise.state": [0.0, 1e-5], "noise.motor_unresolved": {"values": [0, 1], "multiples_of": "x"}}],
        "output": {"traces": "subset", "trace_where": {"learner.exploration_std": 2e-4}, "trace_replicates": [0]},
    }
    text = _toml.document(spec)
    assert tomllib.loads(text) == spec
    assert text.startswith('name = "quick"\nreplicates = 4\n\n[base]\n'), text
    assert "\n[[zip]]\n" in text
