"""The thesis's data: its experiment catalogue, protocols and published numbers.

The one module that reads ``params/thesis.yaml`` and ``params/thesis_values.yaml``:

- :data:`SECTIONS`: the chapter-6 experiment catalogue (thesis sections 6-3 ... 6-5: each experiment's
  table, figures, task and claim), from ``thesis.yaml`` ``experiments``;
- :data:`MANUAL_PROTOCOLS`: the six human-expert protocols of the original code, from ``thesis.yaml``
  ``protocols``;
- :func:`thesis_values`: the thesis's published numbers, by table (``thesis_values.yaml``);
- :func:`load_yaml`: the strict YAML reader every data and parameter file goes through (UTF-8 only,
  duplicate keys refused, numbers only as plain decimals, a mapping at the top; each error names the file);
  :func:`dump_yaml` writes what it reads back unchanged.

Base layer: imports nothing of sarl_lib but ``paths``, so every layer above may read the catalogue.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from sarl_lib import paths

#: The catalogue and the protocols.
THESIS_FILE = "thesis.yaml"
#: The thesis's published numbers.
VALUES_FILE = "thesis_values.yaml"


class DataFileError(ValueError):
    """A data or parameter file is not a readable YAML mapping.

    The message names the file.
    """


class NumberFormatError(yaml.YAMLError):
    """An unquoted scalar reads as a number but is not written as a plain decimal.

    The message names the key, the line and the value as written (the file is added by :func:`load_yaml`).
    """


_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
#: The tag :class:`_PlainNumbers` gives a number written in any other way (refused when read).
_ODD_NUMBER_TAG = "tag:sarl,2026:odd-number"
#: An integer as JSON writes it: an optional minus, no leading zero, no '+', '_', base prefix or ':'.
PLAIN_INT = re.compile(r"-?(?:0|[1-9][0-9]*)")
#: A real as JSON writes it (a point with digits on both sides and/or an exponent), or YAML's infinities
#: and NaN (``.inf``, ``-.inf``, ``.nan``: a parameter's rule refuses them where a finite number is needed).
PLAIN_FLOAT = re.compile(
    r"-?(?:0|[1-9][0-9]*)(?:\.[0-9]+(?:[eE][-+]?[0-9]+)?|[eE][-+]?[0-9]+)|-?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN)"
)
#: Numbers of the YAML 1.2 core schema (what a YAML 1.2 reader takes for one).
_YAML12_INT = re.compile(r"[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+")
_YAML12_FLOAT = re.compile(
    r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN)"
)


class _PlainNumbers:
    """Resolver: a number only as a plain decimal (:data:`PLAIN_INT`, :data:`PLAIN_FLOAT`).

    An unquoted scalar that YAML 1.1 (PyYAML) or YAML 1.2 reads as a number but that is written any other
    way (``1:30``: 90 to PyYAML, text to YAML 1.2; ``0x10``; ``0o17``; ``010``: 8 or 10; ``1_000``; ``+5``;
    ``.5``) gets :data:`_ODD_NUMBER_TAG` and is refused when read. A plain decimal is read as YAML 1.2
    reads it (``1e-3`` is 0.001, where PyYAML alone keeps the text)."""

    def resolve(self, kind: type, value: str, implicit: tuple[bool, bool]) -> str:
        if kind is yaml.ScalarNode and implicit[0]:
            if PLAIN_INT.fullmatch(value):
                return _INT_TAG
            if PLAIN_FLOAT.fullmatch(value):
                return _FLOAT_TAG
            tag = super().resolve(kind, value, implicit)  # type: ignore[misc]
            if tag in (_INT_TAG, _FLOAT_TAG) or _yaml12_number(value) is not None:
                return _ODD_NUMBER_TAG
            return tag
        return super().resolve(kind, value, implicit)  # type: ignore[misc]


def _yaml12_number(text: str) -> int | float | None:
    """The number a YAML 1.2 (core schema) reader takes ``text`` for, or None for text."""
    if _YAML12_INT.fullmatch(text):
        return int(text, 8 if text.startswith("0o") else 16) if text[:2] in ("0o", "0x") else int(text)
    if _YAML12_FLOAT.fullmatch(text):
        return float(text.lower().replace(".inf", "inf").replace(".nan", "nan"))
    return None


def _yaml11_reading(text: str) -> str:
    """What PyYAML (YAML 1.1) reads the unquoted scalar ``text`` as, for messages."""
    loader = yaml.SafeLoader("")
    try:
        value = loader.construct_object(
            yaml.ScalarNode(yaml.SafeLoader.resolve(loader, yaml.ScalarNode, text, (True, False)), text)
        )
    finally:
        loader.dispose()
    return repr(value) if isinstance(value, (int, float)) else f"the text {text!r}"


def _refuse_odd_numbers(node: yaml.Node, where: str, seen: set[int]) -> None:
    """Raise :class:`NumberFormatError` at the first odd number under ``node`` (``where``: its key path)."""
    if id(node) in seen:
        return
    seen.add(id(node))
    if isinstance(node, yaml.ScalarNode) and node.tag == _ODD_NUMBER_TAG:
        y12 = _yaml12_number(node.value)
        readings = f"YAML 1.1 (PyYAML) reads it as {_yaml11_reading(node.value)}" + (
            f", YAML 1.2 as {y12!r}" if y12 is not None else ", YAML 1.2 as text"
        )
        raise NumberFormatError(
            f"line {node.start_mark.line + 1}: {where or 'the document'} = {node.value} is not a plain "
            f"decimal number ({readings}); write an integer as 20 or -1, a real as 0.5 or 1.5e-3, "
            f'or quote a text ("{node.value}")'
        )
    if isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _refuse_odd_numbers(item, f"{where}[{i}]", seen)
    elif isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            name = key.value if isinstance(key, yaml.ScalarNode) else "?"
            _refuse_odd_numbers(key, f"{where} (a key)" if where else "a key", seen)
            _refuse_odd_numbers(value, f"{where}.{name}" if where else name, seen)


class _StrictLoader(_PlainNumbers, yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice and a number not written as a plain decimal.

    PyYAML itself keeps the last of two equal keys, and reads ``1:30`` as 90 and ``0x10`` as 16.
    """

    def construct_document(self, node: yaml.Node) -> Any:
        _refuse_odd_numbers(node, "", set())
        return super().construct_document(node)


class _StrictDumper(_PlainNumbers, yaml.SafeDumper):
    """``yaml.SafeDumper`` that quotes every text :class:`_StrictLoader` would read as a number."""


def _no_duplicates(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, f"unhashable key {key!r}", key_node.start_mark
            ) from None
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first on line {seen[key] + 1})", key_node.start_mark
            )
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _no_duplicates)


def load_yaml(path: Path | str) -> dict[str, Any]:
    """The YAML mapping in ``path`` (an empty file is an empty mapping).

    Raises :class:`DataFileError` naming the file when it is missing, not a regular file, not UTF-8, not
    valid YAML, holds a key twice in one mapping, writes a number other than as a plain decimal
    (:class:`_PlainNumbers`: the message names the key, the line and the value as written), or is not a
    mapping at the top."""
    path = Path(path)
    where = paths.relative(path)
    if not path.exists():
        raise DataFileError(f"{where}: file not found")
    if not path.is_file():
        raise DataFileError(f"{where}: not a regular file")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataFileError(
            f"{where}: not UTF-8 text (byte {exc.start}: {exc.object[exc.start : exc.start + 1]!r})"
        ) from None
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 -- a SafeLoader subclass
    except NumberFormatError as exc:
        raise DataFileError(f"{where} {exc}") from None
    except yaml.YAMLError as exc:
        raise DataFileError(f"{where}: not valid YAML: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise DataFileError(f"{where}: expected a mapping of key: value, got {type(data).__name__}")
    return data


def dump_yaml(data: Any) -> str:
    """``data`` as YAML text that :func:`load_yaml` reads back to the same values (keys in order)."""
    return yaml.dump(data, Dumper=_StrictDumper, sort_keys=False)


# -- the experiment catalogue ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Section:
    """One chapter-6 experiment: a thesis section, its table and figures.

    ``thesis.yaml`` explains the fields; ``experiment`` names its run and its record.
    """

    experiment: str
    section: str
    title: str
    table: str
    first_figure: int
    task: str
    variance_features: bool
    human: bool
    claim: str

    @property
    def figures(self) -> dict[str, int]:
        """Thesis figure number of each figure kind of this section."""
        n = self.first_figure
        out = {
            "trajectories-single": n,
            "trajectories-multi": n + 1,
            "convergence-single": n + 2,
            "convergence-multi": n + 3,
        }
        if not self.variance_features:
            out["reward-surfaces-multi"] = n + 4
        return out

    def figure_name(self, kind: str) -> str:
        return f"fig-6-{self.figures[kind]}-{kind}"


@dataclass(frozen=True)
class ManualProtocol:
    """One of the thesis's six human-expert protocols.

    ``thesis.yaml`` explains the fields.
    """

    name: str
    original: str
    task: Literal["viapoint", "viapoint_viaplane"]
    reward: Literal["single", "multi"]
    variance_features: bool
    tol: float
    title: str


def _records(cls: type, block: str, key_field: str, data: dict[str, Any], where: str) -> dict[str, Any]:
    """``{name: cls(...)}`` from mapping ``data[block]``; every field required, no other key allowed."""
    entries = data.get(block)
    if not isinstance(entries, dict) or not entries:
        raise DataFileError(f"{where}: missing the {block!r} block (a mapping of name: fields)")
    fields = [f.name for f in dataclasses.fields(cls) if f.name != key_field]
    out = {}
    for name, entry in entries.items():
        got = set(entry) if isinstance(entry, dict) else set()
        if got != set(fields):
            raise DataFileError(
                f"{where}: {block}.{name} must have exactly the fields {', '.join(fields)}; "
                f"missing {sorted(set(fields) - got)}, unknown {sorted(got - set(fields))}"
            )
        out[str(name)] = cls(**{key_field: str(name)}, **{f: entry[f] for f in fields})
    return out


@functools.lru_cache(maxsize=4)
def _catalogue(params_dir: Path) -> tuple[dict[str, Section], dict[str, ManualProtocol]]:
    path = params_dir / THESIS_FILE
    data = load_yaml(path)
    where = paths.relative(path)
    return (
        _records(Section, "experiments", "experiment", data, where),
        _records(ManualProtocol, "protocols", "name", data, where),
    )


def sections(params_dir: Path | None = None) -> dict[str, Section]:
    """The chapter-6 experiments by name, in the thesis's order."""
    return dict(_catalogue(Path(params_dir or paths.PARAMS).resolve())[0])


def manual_protocols(params_dir: Path | None = None) -> dict[str, ManualProtocol]:
    """The human-expert protocols by name."""
    return dict(_catalogue(Path(params_dir or paths.PARAMS).resolve())[1])


#: The chapter-6 experiments (``params/thesis.yaml`` ``experiments``), read at import.
SECTIONS: dict[str, Section] = sections()
#: The human-expert protocols (``params/thesis.yaml`` ``protocols``), read at import.
MANUAL_PROTOCOLS: dict[str, ManualProtocol] = manual_protocols()


# -- the thesis's numbers --------------------------------------------------------------------------------
def thesis_values(table: str | None = None, params_dir: Path | None = None) -> dict[str, Any]:
    """The thesis's published numbers (``params/thesis_values.yaml``), all or one table's."""
    path = Path(params_dir or paths.PARAMS) / VALUES_FILE
    data = load_yaml(path)
    if table is None:
        return data
    if table not in data:
        raise DataFileError(f"{paths.relative(path)}: no table {table!r}; tables: {', '.join(data)}")
    return data[table]
