"""The thesis's data: its experiment catalogue, protocols and published numbers.

The one module that reads ``params/thesis.yaml`` and ``params/thesis_values.yaml``:

- :data:`SECTIONS`: the chapter-6 experiment catalogue (thesis sections 6-3 ... 6-5: each experiment's
  table, figures, task and claim), from ``thesis.yaml`` ``experiments``;
- :data:`MANUAL_PROTOCOLS`: the six human-expert protocols of the original code, from ``thesis.yaml``
  ``protocols``;
- :func:`thesis_values`: the thesis's published numbers, by table (``thesis_values.yaml``);
- :func:`load_yaml`: the strict YAML reader every data and parameter file goes through (UTF-8 only,
  duplicate keys refused, a mapping at the top; each error names the file).

Base layer: imports nothing of sarl_lib but ``paths``, so every layer above may read the catalogue.
"""

from __future__ import annotations

import dataclasses
import functools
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


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in a mapping.

    PyYAML itself keeps the last of them.
    """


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
    valid YAML, holds a key twice in one mapping, or is not a mapping at the top."""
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
    except yaml.YAMLError as exc:
        raise DataFileError(f"{where}: not valid YAML: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise DataFileError(f"{where}: expected a mapping of key: value, got {type(data).__name__}")
    return data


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
