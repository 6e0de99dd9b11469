"""The rating field: what its text means, in pure functions the window calls.

The rating window's keyboard field (:mod:`sarl_lib.rating.window`) is a number field. Its text is read in one
of four ways (:func:`read`):

* **stale** -- the text extends the one the window last acted on: typed before the browser got the emptied
  field, i.e. before the next query appeared (while the learner worked). Not used, and the window says so.
* **key** -- a key of the window's key table typed into an *empty* field (:data:`KEYS`: ``z`` rates 0,
  ``u`` undoes). Key letters can never be part of a number this field accepts, and they act only alone, so
  typing ``nan`` or ``inf`` never acts.
* **enter** -- the text holds an Enter: rate the number before it, or refuse it saying what was wrong; keys
  after the Enter (sent in the same update by the browser) were typed before the next query appeared.
* **typing** -- anything else: the number chosen so far (or why there is none yet).

Numbers (:func:`parse_rating`) are plain decimals: digits with an optional point, one optional leading sign
(so ``-1`` is refused as outside the scale, not as gibberish), surrounding spaces ignored, ``-0`` read as 0.
Refused, each with its reason: ``nan``, ``inf`` and other words, exponents (``1e1``), a decimal comma
(``7,5``), a value off the scale (``11``) and a value between the scale's steps (``7.25`` on the thesis's
0.1 step: the rating logged is exactly the one the readout shows). The value is the float of the decimal text
(``float("7.3")``), so it is logged as typed.

The key table is data (key -> action name) so another window -- e.g. one comparing two rollouts with its own
keys -- reads its field with the same :func:`read` and its own table.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from typing import Any, Mapping

from sarl_lib.rating.records import RatingScale, SessionError

#: The rating window's keys (act when typed into an empty field): key -> action name.
KEYS: Mapping[str, str] = {"z": "zero", "u": "undo"}

#: What the window says of keys typed before the query they would act on appeared.
TYPED_EARLY = "typed before the query appeared, not used"

_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)")


class FieldError(SessionError):
    """The field's text is not a rating; the message says why (and what to type instead)."""


@dataclass(frozen=True)
class FieldInput:
    """What the field's text means (see the module docstring).

    Attributes
    ----------
    kind : "stale", "key", "enter" or "typing".
    text : the first line of the text, spaces stripped ("" for none); for kind "stale" what was typed after
        the text acted on, an Enter shown as \u23ce.
    action : the key's action name (kind "key"), else None.
    value : the rating typed (kind "enter" or "typing"), or None when there is none.
    problem : why ``text`` is no rating (kinds "enter" and "typing"; None when it is one or is empty).
    late : kind "enter": what was typed after the Enter ("" for nothing), an Enter shown as \u23ce. The
        browser sends keys typed in quick succession in one update, so these are the keys typed while the
        learner worked on the Enter: not used.
    """

    kind: str
    text: str
    action: str | None = None
    value: float | None = None
    problem: str | None = None
    late: str = ""


def _scale_text(scale: RatingScale) -> str:
    return f"{scale.low:g}\u2013{scale.high:g}"


def _step_decimals(step: float) -> int:
    """Decimals of the scale's step (0.1 -> 1, 0.5 -> 1, 1 -> 0)."""
    return max(0, -Decimal(repr(float(step))).normalize().as_tuple().exponent)


def on_step(value: Decimal, scale: RatingScale) -> bool:
    """Whether ``value`` is ``low + k step`` for a whole ``k`` (exactly, in decimal)."""
    steps = (value - Decimal(repr(float(scale.low)))) / Decimal(repr(float(scale.step)))
    return steps == steps.to_integral_value()


def _step_problem(text: str, scale: RatingScale) -> str:
    decimals = _step_decimals(scale.step)
    if scale.step == 10.0**-decimals:
        what = (
            "whole numbers" if decimals == 0 else ("one decimal" if decimals == 1 else f"{decimals} decimals")
        )
        return f"{what}: {text}"
    return f"steps of {scale.step:g} from {scale.low:g}: {text}"


def parse_rating(text: str, scale: RatingScale) -> float:
    """The rating typed as ``text`` (see the module docstring for what is a number).

    Parameters
    ----------
    text : the field's text without the Enter.
    scale : the session's :class:`~sarl_lib.rating.records.RatingScale` (range and step).

    Returns
    -------
    float : the rating, on the scale and on its step; ``-0`` gives ``0.0``.

    Raises
    ------
    FieldError naming what is wrong: nothing typed, not a number, a comma, off the scale, between steps.
    """
    t = str(text).strip()
    if not t:
        raise FieldError(f"nothing typed: type a rating {_scale_text(scale)}, then Enter")
    if re.fullmatch(r"[+-]?[0-9]*,[0-9]*", t) and t.strip("+-,"):
        raise FieldError(f"use a point, not a comma: {t.replace(',', '.')}")
    if not _NUMBER.fullmatch(t):
        raise FieldError(
            f"{t!r} is not a rating: type a number {_scale_text(scale)} with digits and a point "
            f"(keys {', '.join(KEYS)} act only in an empty field)"
        )
    try:
        exact = Decimal(t)
    except InvalidOperation:  # pragma: no cover - the pattern admits only decimals
        raise FieldError(f"{t!r} is not a rating") from None
    if not Decimal(repr(float(scale.low))) <= exact <= Decimal(repr(float(scale.high))):
        raise FieldError(f"{t} is outside {_scale_text(scale)}")
    if not on_step(exact, scale):
        raise FieldError(_step_problem(t, scale))
    return float(t) + 0.0  # + 0.0: -0 -> 0.0


def check_rating(value: Any, scale: RatingScale) -> float:
    """A rating given as a number (slider, API): finite, on the scale and on its step, as a float.

    Raises :class:`SessionError` (finite / on the scale, :meth:`RatingScale.check`) or :class:`FieldError`
    (between steps). The step is checked on the shortest decimal of the float (``repr``), so the slider's
    ``0.30000000000000004`` is not a step value but ``0.3`` is.
    """
    rating = scale.check(value)
    if not on_step(Decimal(repr(rating)), scale):
        raise FieldError(_step_problem(repr(rating), scale))
    return rating + 0.0


def read(raw: str, acted: str | None, keys: Mapping[str, str] = KEYS, *, scale: RatingScale) -> FieldInput:
    """What the field's whole text ``raw`` means, given the text last acted on (``acted``; None: none).

    Letters are compared lower-cased. See the module docstring for the four kinds.
    """
    raw = str(raw).lower()
    if acted and raw != acted and raw.startswith(acted):
        return FieldInput("stale", raw[len(acted) :].replace("\n", "\u23ce"))
    text, enter, rest = raw.split("\n", 1)[0].strip(), "\n" in raw, raw.partition("\n")[2]
    if text in keys and raw.strip() == text:
        return FieldInput("key", text, action=keys[text])
    value = problem = None
    if text:
        try:
            value = parse_rating(text, scale)
        except FieldError as exc:
            problem = str(exc)
    late = rest.replace("\n", "\u23ce").strip()
    return FieldInput("enter" if enter else "typing", text, value=value, problem=problem, late=late)


def refuse(got: FieldInput) -> None:
    """Raise the :class:`FieldError` of a text that is no rating (``got.problem``): nothing is logged."""
    raise FieldError(f"{got.problem}; nothing was logged")


def logged(value: float) -> str:
    """A rating as the session log holds it (its float's shortest decimal: 7.3, 0.0, 10.0)."""
    if not math.isfinite(value):
        raise ValueError(f"a logged rating is finite; got {value!r}")
    return repr(float(value))
