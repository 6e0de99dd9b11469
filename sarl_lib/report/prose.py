"""The report's prose that is data: ``params/conclusions.yaml`` (the one module that reads it).

- :func:`claims`: the thesis's conclusions that chapter 7 checks, by key, each a :class:`Claim`;
- :func:`numbers`: the constants the rules use (e.g. the thesis's "reasonable accuracy" distance);
- :func:`why_different`: why a reproduced number can differ from the thesis's;
- :func:`captions`: the captions of the report's figures;
- :func:`discrepancies`: the points where the thesis's text and the original code differ, as
  :class:`Discrepancy` records, and :func:`discrepancy_table`.

Every error names the file and the entry.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import pandas as pd

from sarl_lib import paths, thesis

FILE = "conclusions.yaml"
#: What a discrepancy's ``follows`` may say.
FOLLOWS = ("thesis", "original code", "both agree", "neither")


class ProseError(ValueError):
    """``params/conclusions.yaml`` is missing a block or an entry has the wrong fields."""


@dataclass(frozen=True)
class Claim:
    """One conclusion of the thesis and the rule that decides it.

    One conclusion of the thesis: what it says, where, and the rule that decides it (``{name}`` fields
    filled from :func:`numbers`)."""

    key: str
    claim: str
    thesis: str
    rule: str


@dataclass(frozen=True)
class Discrepancy:
    """A point where the thesis's text and the original code differ.

    A point where the thesis's text and the original code (facts §9) differ, and what this project does."""

    point: str
    thesis: str
    original: str
    follows: str  # one of FOLLOWS
    detail: str


def _entry(cls: type, value: Any, where: str, **extra: str):
    names = [f.name for f in fields(cls) if f.name not in extra]
    got = set(value) if isinstance(value, dict) else set()
    if got != set(names):
        raise ProseError(
            f"{where} must have exactly the fields {', '.join(names)}; missing "
            f"{sorted(set(names) - got)}, unknown {sorted(got - set(names))}"
        )
    return cls(**extra, **{n: str(value[n]) for n in names})


@functools.lru_cache(maxsize=4)
def _load(path: Path) -> dict[str, Any]:
    where = paths.relative(path)
    try:
        data = thesis.load_yaml(path)  # strict: UTF-8, no key twice, a mapping
    except thesis.DataFileError as exc:
        raise ProseError(str(exc)) from None
    for block in (
        "numbers",
        "rule_without_person",
        "conclusions",
        "why_different",
        "discrepancies",
        "captions",
    ):
        if block not in data:
            raise ProseError(f"{where}: missing the {block!r} block")
    claims = {
        str(k): _entry(Claim, v, f"{where}: conclusions.{k}", key=str(k))
        for k, v in data["conclusions"].items()
    }
    disc = tuple(
        _entry(Discrepancy, v, f"{where}: discrepancies[{i}]") for i, v in enumerate(data["discrepancies"])
    )
    for i, d in enumerate(disc):
        if d.follows not in FOLLOWS:
            raise ProseError(
                f"{where}: discrepancies[{i}].follows = {d.follows!r} must be one of "
                f"{', '.join(map(repr, FOLLOWS))}"
            )
    nums = {str(k): float(v) for k, v in data["numbers"].items()}
    claims = {k: Claim(c.key, c.claim, c.thesis, c.rule.format(**nums)) for k, c in claims.items()}
    return {
        "numbers": nums,
        "claims": claims,
        "discrepancies": disc,
        "why_different": str(data["why_different"]),
        "rule_without_person": str(data["rule_without_person"]),
        "captions": {str(k): str(v) for k, v in data["captions"].items()},
    }


def _data(params_dir: Path | None = None) -> dict[str, Any]:
    return _load((Path(params_dir or paths.PARAMS) / FILE).resolve())


def claims(params_dir: Path | None = None) -> dict[str, Claim]:
    """The checked conclusions by key, in the report's order."""
    return dict(_data(params_dir)["claims"])


def claim(key: str) -> Claim:
    """One conclusion; a KeyError names the known keys."""
    known = claims()
    if key not in known:
        raise KeyError(f"{FILE}: no conclusion {key!r}; known: {', '.join(known)}")
    return known[key]


def numbers() -> dict[str, float]:
    """The constants of the rules (``numbers`` block)."""
    return dict(_data()["numbers"])


def rule_without_person() -> str:
    """The rule shown for a claim about people when only the simulated rater answered."""
    return _data()["rule_without_person"]


def why_different() -> str:
    """Why a reproduced mean can leave the thesis's mean ± std for reasons other than sampling."""
    return _data()["why_different"]


def discrepancies() -> tuple[Discrepancy, ...]:
    """Thesis vs original code, point by point."""
    return _data()["discrepancies"]


def captions() -> dict[str, str]:
    """Figure captions: chapters 1-5 by file stem, chapter 6 by figure kind ("trajectories-single", ...)."""
    return dict(_data()["captions"])


def discrepancy_table():
    """:func:`discrepancies` as a DataFrame (columns point, thesis, original code, project follows, how)."""
    return pd.DataFrame(
        [
            {
                "point": d.point,
                "thesis": d.thesis,
                "original code": d.original,
                "project follows": d.follows,
                "how": d.detail,
            }
            for d in discrepancies()
        ]
    )
