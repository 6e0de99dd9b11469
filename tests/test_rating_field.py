"""The rating field's reading of its text (sarl_lib.rating.field): a number field, keys only alone.

Expected values are written out by hand from the field's rules (module docstring): plain decimals on the
0-10 scale in steps of 0.1, everything else refused with its reason.
"""

from __future__ import annotations

import math

import pytest

from sarl_lib.rating import field
from sarl_lib.rating.records import DEFAULT_SCALE, RatingScale, SessionError


@pytest.mark.parametrize(
    "text, value",
    [
        ("7", 7.0),
        ("7.3", 7.3),
        ("  7.3 ", 7.3),  # spaces around are ignored
        ("7.", 7.0),
        (".5", 0.5),
        ("0", 0.0),
        ("-0", 0.0),
        ("+10", 10.0),
        ("10.0", 10.0),
        ("07", 7.0),
    ],
)
def test_plain_decimals_on_the_scale_and_its_step_are_ratings(text, value):
    got = field.parse_rating(text, DEFAULT_SCALE)
    assert got == value and type(got) is float
    assert math.copysign(1.0, got) == 1.0  # -0 is logged as 0.0


@pytest.mark.parametrize(
    "text, reason",
    [
        ("nan", "'nan' is not a rating"),
        ("inf", "'inf' is not a rating"),
        ("-inf", "'-inf' is not a rating"),
        ("1e1", "'1e1' is not a rating"),
        ("7,5", "use a point, not a comma: 7.5"),
        ("7.25", "one decimal: 7.25"),
        ("0.05", "one decimal: 0.05"),
        ("11", "11 is outside 0\u201310"),
        ("10.1", "10.1 is outside 0\u201310"),
        ("-1", "-1 is outside 0\u201310"),
        ("", "nothing typed"),
        ("   ", "nothing typed"),
        ("7 5", "'7 5' is not a rating"),
        ("7..5", "'7..5' is not a rating"),
        ("\u0663", "is not a rating"),  # an Arabic-Indic digit: float() would take it
        ("-", "'-' is not a rating"),
    ],
)
def test_other_text_is_refused_with_its_reason(text, reason):
    with pytest.raises(field.FieldError, match=reason.replace(".", r"\.")):
        field.parse_rating(text, DEFAULT_SCALE)


def test_the_step_and_range_follow_the_session_scale():
    halves = RatingScale(low=1.0, high=5.0, step=0.5)
    assert field.parse_rating("4.5", halves) == 4.5
    with pytest.raises(field.FieldError, match="steps of 0.5 from 1: 4.2"):
        field.parse_rating("4.2", halves)
    with pytest.raises(field.FieldError, match="0 is outside 1\u20135"):
        field.parse_rating("0", halves)
    whole = RatingScale(low=0.0, high=100.0, step=1.0)
    with pytest.raises(field.FieldError, match="whole numbers: 7.5"):
        field.parse_rating("7.5", whole)


def test_numbers_from_the_slider_or_the_api_are_checked_for_the_step_too():
    assert field.check_rating(7.3, DEFAULT_SCALE) == 7.3
    assert math.copysign(1.0, field.check_rating(-0.0, DEFAULT_SCALE)) == 1.0
    with pytest.raises(field.FieldError, match="one decimal: 7.25"):
        field.check_rating(7.25, DEFAULT_SCALE)
    with pytest.raises(field.FieldError, match="one decimal"):  # 0.1 + 0.2: not the decimal 0.3
        field.check_rating(0.1 + 0.2, DEFAULT_SCALE)
    with pytest.raises(SessionError, match="finite"):
        field.check_rating(float("nan"), DEFAULT_SCALE)
    with pytest.raises(SessionError, match="outside the scale"):
        field.check_rating(11, DEFAULT_SCALE)


def _read(raw, acted=None):
    return field.read(raw, acted, scale=DEFAULT_SCALE)


def test_keys_act_only_alone_in_the_empty_field():
    assert _read("z") == field.FieldInput("key", "z", action="zero")
    assert _read("U") == field.FieldInput("key", "u", action="undo")
    for raw in ("7z", "zz", "z7", "nan", "n", "inf", "u7"):
        got = _read(raw)
        assert got.kind == "typing" and got.action is None and got.value is None and got.problem, raw
    # every prefix of the words float() reads as numbers is typing, never a key
    for word in ("nan", "inf", "infinity", "1e1", "-0"):
        for i in range(1, len(word) + 1):
            assert _read(word[:i]).kind == "typing", word[:i]
    assert set(field.KEYS).isdisjoint(set("0123456789.,+-e nafity"))


def test_enter_typing_and_stale_text():
    assert _read("7.3\n") == field.FieldInput("enter", "7.3", value=7.3)
    assert _read("7.3") == field.FieldInput("typing", "7.3", value=7.3)
    got = _read("11\n")
    assert (got.kind, got.value, got.problem) == ("enter", None, "11 is outside 0\u201310")
    assert _read("\n") == field.FieldInput("enter", "")
    # text extending the one acted on was typed before the next query appeared
    assert _read("7\n4\n", acted="7\n") == field.FieldInput("stale", "4\u23ce")
    assert _read("uu", acted="u").kind == "stale"
    assert _read("7\n", acted="7\n").kind == "enter"  # the same text again: new typing
    assert _read("4", acted="7\n").kind == "typing"


def test_logged_is_the_session_files_decimal():
    assert [field.logged(v) for v in (7.3, 0.0, 10.0)] == ["7.3", "0.0", "10.0"]
    with pytest.raises(ValueError, match="finite"):
        field.logged(math.inf)
