import math

import numpy as np
import pytest

from relopush_env.checks import as_float, check_keys, check_number, describe, show
from relopush_env.errors import ConfigError, ScenarioError


def test_values_are_shown_cut_to_40_characters_and_never_fail():
    assert show("abc") == "'abc'"
    assert show("x" * 50) == "'" + "x" * 36 + "..."
    assert len(show(list(range(100)))) == 40
    assert show(10**5000) == "a int too large to show"  # repr refuses integers of more than 4300 digits
    assert describe([1, 2]) == "list [1, 2]"
    assert describe(10**5000) == "a int too large to show"


def test_numbers_are_python_or_numpy_numbers_never_bools():
    assert as_float(3) == 3.0
    assert as_float(np.float32(0.5)) == 0.5
    assert as_float(np.int64(7)) == 7.0
    assert as_float(10**400) == math.inf  # beyond the float range: infinite, not an OverflowError
    for value in (True, np.bool_(False), "1", None, [1.0]):
        assert as_float(value) is None, value
    assert as_float(np.int64(7), (int, float)) is None
    assert as_float(np.float64(2.5), (int, float)) == 2.5  # a subclass of float


@pytest.mark.parametrize(
    ("value", "text", "message"),
    [
        ("x", None, "f: expected a number, got 'x'"),
        (False, None, "f: expected a number, got False"),
        (math.nan, None, "f: expected a finite number, got nan"),
        (10**400, None, "f: expected a finite number, got 1000000000000000000000000000000000000..."),
        (-2e6, None, "f: expected a number of magnitude at most 1e+06, got -2000000.0"),
        (-2e6, "-2e6", "f: expected a number of magnitude at most 1e+06, got '-2e6'"),
        (None, "abc", "f: expected a number, got 'abc'"),
    ],
)
def test_number_checks_name_the_field_and_show_the_value(value, text, message):
    with pytest.raises(ScenarioError) as info:
        check_number(value, "f", ScenarioError, limit=1e6, text=text)
    assert str(info.value) == message


def test_number_checks_return_floats_within_the_limit():
    assert check_number(np.int32(-3), "f", ScenarioError, limit=3.0) == -3.0
    assert check_number(1e300, "f", ConfigError) == 1e300


def test_key_checks_report_the_first_unknown_key_then_the_first_missing_one():
    known, required = ("pose", "id", "size"), ("id", "pose")
    check_keys({"id": "b1", "pose": [0, 0, 0]}, "o", known, required, ScenarioError)
    with pytest.raises(ScenarioError) as info:
        check_keys({"mass": 1, "colour": 2}, "o", known, required, ScenarioError)
    assert str(info.value) == "o: unknown key 'mass' (known keys: pose, id, size)"
    with pytest.raises(ScenarioError) as info:
        check_keys({"size": [1, 1]}, "o", known, required, ScenarioError)
    assert str(info.value) == "o: missing key 'id'"
    long_key = "k" * 50
    with pytest.raises(ConfigError) as info:
        check_keys({long_key: 1}, "c.yaml", ("a",), (), ConfigError, of=" for C", shown=repr)
    assert str(info.value) == f"c.yaml: unknown key {long_key!r} for C (known keys: a)"
    with pytest.raises(ScenarioError, match=r"unknown key 'kkkk[k]+\.\.\. \(known"):
        check_keys({long_key: 1}, "o", ("a",), (), ScenarioError)
