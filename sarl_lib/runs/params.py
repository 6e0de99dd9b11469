"""Parameter files: profiles, resolution and checks against the notebook they feed.

Layout (all under ``params/``)::

    <notebook>.yaml           one run of notebooks/<notebook>.ipynb  -> report/<notebook>.ipynb
    <notebook>/<run>.yaml     one of several runs of that notebook   -> report/<notebook>/<run>.ipynb
    profiles/<profile>.yaml   overrides shared by every run (e.g. quick: fewer trials and updates)
    thesis_values.yaml        the thesis's published numbers, by table (data, not parameters)
    thesis.yaml               the experiment catalogue and the human-expert protocols (data)
    conclusions.yaml          the thesis's conclusions and the thesis-vs-code decisions (data)

A run file holds the thesis values under ``full:`` and, optionally, per-profile overrides for that run
under the profile's name::

    full:
      n_trials: 20
      n_updates: 49
    quick:          # optional; applied after profiles/quick.yaml
      n_updates: 15

Resolving a run for profile P takes ``full``, then the keys of ``profiles/P.yaml`` that the run has (a
profile is shared, so a key that one notebook lacks is skipped; a key that no notebook has is refused), then
the run's own ``P:`` block, and sets ``profile: P``. The result must match the notebook's ``parameters``
cell exactly (papermill only warns on unknown names): an unknown or a missing key raises
:class:`ParamsError` naming the key and the file. Each value must have the type of the notebook's default
(an int is accepted for a float) and pass its rule in :data:`sarl_lib.runs.rules.RULES` (finite numbers
within bounds, choices, addresses); the ``full`` block is checked on its own too, so a bad thesis value is
refused even under a profile that overrides it. Files are read strictly (UTF-8, no duplicate keys;
:func:`sarl_lib.thesis.load_yaml`), and a number must be written as a plain decimal: an integer as ``20``
or ``-1``, a real as ``0.5`` or ``1.5e-3``; any other form (PyYAML's YAML 1.1 reads ``1:30`` as 90,
``0x10`` as 16 and ``010`` as 8) is refused naming the key, the value as written and the file.
``resolve-all`` checks every run under every profile and probes each
``scheduler`` address before it writes anything, so a bad file stops ``make reproduce`` before any kernel
starts, with a message naming the key, the value and the file.
"""

from __future__ import annotations

import argparse
import ast
import functools
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sarl_lib import files, paths, thesis
from sarl_lib.runs import estimate, rules

#: Keys the resolver sets itself; every notebook declares them and no run file may.
RESERVED = ("profile",)
#: Files and folders under params/ that are not runs (tasks/: task data, sarl_lib.tasks.load_task).
NOT_RUNS = ("thesis_values.yaml", "thesis.yaml", "conclusions.yaml", "profiles", "tasks")
#: The block of a run file that holds the thesis values.
FULL = "full"


class ParamsError(ValueError):
    """A parameter file does not fit its notebook.

    The message names the key, the value and the file."""


@dataclass(frozen=True)
class Run:
    """One execution of a chapter notebook with one parameter file."""

    notebook: str
    name: str | None
    params_file: Path

    @property
    def notebook_path(self) -> Path:
        return paths.NOTEBOOKS / f"{self.notebook}.ipynb"

    @property
    def stem(self) -> str:
        """``<notebook>`` or ``<notebook>/<run>``: the output's path below report/ without suffix."""
        return self.notebook if self.name is None else f"{self.notebook}/{self.name}"


def runs(params_dir: Path | None = None) -> list[Run]:
    """Every run defined under ``params/``, sorted by stem."""
    root = Path(params_dir or paths.PARAMS)
    found = [Run(p.stem, None, p) for p in root.glob("*.yaml") if p.name not in NOT_RUNS]
    for sub in root.iterdir() if root.is_dir() else ():
        if sub.is_dir() and sub.name not in NOT_RUNS:
            found += [Run(sub.name, p.stem, p) for p in sub.glob("*.yaml")]
    return sorted(found, key=lambda r: r.stem)


def run_for(params_file: Path | str, params_dir: Path | None = None) -> Run:
    """The :class:`Run` a parameter file defines, from its place under ``params_dir`` (params/)."""
    params_file = Path(params_file).resolve()
    root = Path(params_dir or paths.PARAMS).resolve()
    if params_file.parent == root:
        return Run(params_file.stem, None, params_file)
    return Run(params_file.parent.name, params_file.stem, params_file)


def executed(report: Path | None = None, params_dir: Path | None = None) -> list[Path]:
    """The executed notebooks of ``report``: ``<report>/<stem>.ipynb`` of each run, those that exist.

    Sorted by stem. Only these are counted and published: a temporary, failed or stray notebook in the
    folder is not (the executor's temporary and failed notebooks are never named ``<stem>.ipynb``)."""
    report = Path(report or paths.report_dir())
    return [nb for run in runs(params_dir) if (nb := report / f"{run.stem}.ipynb").is_file()]


def profiles(params_dir: Path | None = None) -> list[str]:
    """Names of the profiles, from ``params/profiles/*.yaml``."""
    return sorted(p.stem for p in (Path(params_dir or paths.PARAMS) / "profiles").glob("*.yaml"))


def load_yaml(path: Path | str) -> dict[str, Any]:
    """A YAML mapping from ``path``, read strictly.

    A YAML mapping from ``path`` (:func:`sarl_lib.thesis.load_yaml`: UTF-8 only, no duplicate keys);
    errors are :class:`ParamsError` naming the file."""
    try:
        return thesis.load_yaml(path)
    except thesis.DataFileError as exc:
        raise ParamsError(str(exc)) from None


def notebook_parameters(notebook: Path | str) -> dict[str, Any]:
    """Names and defaults of a notebook's ``parameters`` cell.

    Names and default values of the notebook's ``parameters`` cell (see :func:`_notebook_parameters`);
    read once per version of the file."""
    notebook = Path(notebook)
    try:
        stat = notebook.stat()
    except OSError:
        raise ParamsError(f"{paths.relative(notebook)}: notebook not found") from None
    return dict(_notebook_parameters(notebook.resolve(), stat.st_mtime_ns, stat.st_size))


@functools.lru_cache(maxsize=64)
def _notebook_parameters(notebook: Path, mtime_ns: int, size: int) -> dict[str, Any]:
    """Names and default values of the notebook's ``parameters`` cell (papermill.inspect_notebook).

    The cell must hold literals only (papermill injects its values after it and recomputes nothing), so
    each default is read back with ``ast.literal_eval``; anything else raises :class:`ParamsError`.
    """
    # late: papermill and nbformat bring nbconvert and jupyter_client; only reading a notebook needs them
    import nbformat
    import papermill

    notebook = Path(notebook)
    _check_parameter_lines(nbformat.read(notebook, as_version=4), notebook)
    found = papermill.inspect_notebook(str(notebook))
    if not found:
        raise ParamsError(f"{paths.relative(notebook)}: no cell tagged 'parameters'")
    defaults = {}
    for name, info in found.items():
        try:
            defaults[name] = ast.literal_eval(info["default"])
        except (ValueError, SyntaxError):
            raise ParamsError(
                f"{paths.relative(notebook)}: parameter {name!r} = {info['default']} is not a "
                "literal; the parameters cell holds literals only"
            ) from None
    return defaults


def _check_parameter_lines(nb, notebook: Path) -> None:
    """Refuse a parameter line papermill would skip.

    papermill skips, with only a log warning, a parameter line holding more than one '=' (one in a
    comment is enough); refuse it instead, naming the line."""
    for cell in nb.cells:
        if "parameters" in cell.get("metadata", {}).get("tags", []):
            for number, line in enumerate(cell.source.splitlines(), 1):
                if not line.strip().startswith("#") and line.count("=") > 1:
                    raise ParamsError(
                        f"{paths.relative(notebook)}: line {number} of the parameters cell has more "
                        f"than one '=' and papermill cannot read it: {line.strip()!r} (keep '=' "
                        "out of the comments)"
                    )


def allowed_experiments() -> tuple[str, ...]:
    """The chapter-6 experiments (:data:`sarl_lib.thesis.SECTIONS`)."""
    return tuple(thesis.SECTIONS)


def _type_name(value: Any) -> str:
    return type(value).__name__


def _same_type(value: Any, default: Any) -> bool:
    if isinstance(default, bool) or isinstance(value, bool):
        return isinstance(value, bool) and isinstance(default, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float))
    if default is None:
        return True
    return isinstance(value, type(default))


def check_value(key: str, value: Any, default: Any, where: str) -> Any:
    """``value`` for ``key``, checked against the default and the rules.

    ``value`` for ``key`` if it has the default's type and passes its rule (:data:`rules.RULES`: finite
    numbers within bounds, one of the choices, an address); else :class:`ParamsError` naming key, value,
    file."""
    if not _same_type(value, default):
        hint = "; write an integer as a plain decimal (20, -1)" if type(default) is int else ""
        raise ParamsError(
            f"{where}: {key} = {value!r} has type {_type_name(value)}; the notebook expects "
            f"{_type_name(default)} (default {default!r}){hint}"
        )
    problem = rules.problem(key, value, default)
    if problem:
        raise ParamsError(f"{where}: {key} = {value!r} {problem}")
    return float(value) if isinstance(default, float) and not isinstance(value, bool) else value


def _overlay(values: dict, overrides: dict, where: str, *, skip_unknown: bool) -> dict:
    out = dict(values)
    for key, value in overrides.items():
        if key in RESERVED:
            raise ParamsError(f"{where}: key {key!r} is set by the resolver; remove it")
        if key not in values:
            if skip_unknown:
                continue
            raise ParamsError(
                f"{where}: unknown key {key!r}: it is not in the {FULL!r} block "
                f"(known: {', '.join(sorted(values))})"
            )
        out[key] = value
    return out


def resolve(
    params_file: Path | str,
    profile: str = FULL,
    *,
    notebook: Path | str | None = None,
    params_dir: Path | None = None,
) -> dict[str, Any]:
    """The checked parameters of the run ``params_file`` under ``profile`` (see the module docstring).

    The ``full`` block is checked on its own first (a bad value there is refused even when the profile
    overrides it), then every key of the profile file against the parameters of all notebooks (a misspelt
    key is refused, not skipped), then the resolved set. ``notebook`` defaults to the notebook the file's
    place names; ``params_dir`` to ``params/``.
    """
    params_file = Path(params_file)
    where = paths.relative(params_file)
    data = load_yaml(params_file)
    prof_names = profiles(params_dir)
    if profile not in prof_names:
        raise ParamsError(
            f"unknown profile {profile!r}; profiles: {', '.join(prof_names)} (files params/profiles/*.yaml)"
        )
    for key in data:
        if key != FULL and key not in prof_names:
            raise ParamsError(
                f"{where}: unknown top-level key {key!r}; expected {FULL!r} or a profile "
                f"name ({', '.join(prof_names)})"
            )
    full = data.get(FULL)
    if not isinstance(full, dict):
        raise ParamsError(f"{where}: missing the {FULL!r} block (a mapping of parameter: value)")
    for key, block in data.items():
        if key != FULL and block is not None and not isinstance(block, dict):
            raise ParamsError(f"{where}: block {key!r} must be a mapping of parameter: value")
    nb = Path(notebook) if notebook else run_for(params_file, params_dir).notebook_path
    values = _overlay(full, full, where, skip_unknown=False)
    check_against_notebook({**values, "profile": FULL}, nb, where)
    profile_file = Path(params_dir or paths.PARAMS) / "profiles" / f"{profile}.yaml"
    shared = load_yaml(profile_file)
    _check_profile_keys(shared, profile_file, extra=[nb] if notebook else [])
    values = _overlay(values, shared, paths.relative(profile_file), skip_unknown=True)
    values = _overlay(values, data.get(profile) or {}, f"{where} (block {profile!r})", skip_unknown=False)
    values["profile"] = profile
    return check_against_notebook(values, nb, where)


def _check_profile_keys(shared: dict[str, Any], profile_file: Path, extra: list[Path]) -> None:
    """Check every key and value of a profile file.

    Every key of a profile file must be a parameter of some notebook (or of ``extra`` notebooks), and its
    value must pass that parameter's check; errors name the profile file."""
    defaults: dict[str, Any] = {}
    for nb in [*sorted(paths.NOTEBOOKS.glob("*.ipynb")), *extra]:
        try:
            defaults = {**notebook_parameters(nb), **defaults}
        except ParamsError:
            continue  # a notebook without parameters takes no profile key
    where = paths.relative(profile_file)
    unknown = sorted(set(shared) - set(defaults))
    if unknown:
        raise ParamsError(
            f"{where}: unknown key {unknown[0]!r}: no notebook has such a parameter "
            f"(all unknown: {', '.join(unknown)})"
        )
    for key, value in shared.items():
        if key in RESERVED:
            raise ParamsError(f"{where}: key {key!r} is set by the resolver; remove it")
        check_value(key, value, defaults[key], where)


def check_against_notebook(values: dict[str, Any], notebook: Path | str, where: str) -> dict[str, Any]:
    """``values`` with types normalised, if its keys are exactly the notebook's parameters."""
    defaults = notebook_parameters(notebook)
    nb = paths.relative(Path(notebook))
    unknown = sorted(set(values) - set(defaults))
    missing = sorted(set(defaults) - set(values))
    if unknown:
        raise ParamsError(
            f"{where}: unknown key {unknown[0]!r} (not a parameter of {nb}; "
            f"all unknown: {', '.join(unknown)})"
        )
    if missing:
        raise ParamsError(
            f"{where}: missing key {missing[0]!r} (a parameter of {nb}; all missing: {', '.join(missing)})"
        )
    return {key: check_value(key, values[key], defaults[key], where) for key in defaults}


def current(notebook: str, namespace: dict[str, Any]) -> dict[str, Any]:
    """The notebook's parameters as they stand in the kernel, checked.

    The values of ``notebook``'s parameters as they stand in ``namespace`` (the kernel's ``globals()``),
    checked like a parameter file, so an edited parameters cell in JupyterLab fails as early and as clearly
    as a bad file under ``make reproduce``."""
    nb = paths.NOTEBOOKS / f"{notebook}.ipynb"
    defaults = notebook_parameters(nb)
    missing = [k for k in defaults if k not in namespace]
    if missing:
        raise ParamsError(
            f"notebook {notebook}: parameter {missing[0]!r} is not defined; run the parameters cell"
        )
    return {k: check_value(k, namespace[k], defaults[k], f"notebook {notebook}") for k in defaults}


def write_resolved(params_file: Path | str, profile: str, output: Path | str) -> bool:
    """Resolve and write the YAML papermill reads with ``-f``; rewrite only if the content changed.

    Returns whether the file was (re)written, so that Make rebuilds a chapter only when its resolved
    parameters changed (a profile switch changes them; re-resolving the same ones does not).
    """
    params_file, output = Path(params_file), Path(output)
    return _write_if_changed(output, _resolved_text(params_file, profile, resolve(params_file, profile)))


def _resolved_text(params_file: Path, profile: str, values: dict[str, Any]) -> str:
    return (
        f"# Resolved from {paths.relative(params_file)} with profile {profile!r} by sarl_lib.runs.params.\n"
        + thesis.dump_yaml(values)
    )


def resolve_all(
    profile: str, outdir: Path | str, params_dir: Path | None = None, *, probe: bool = True
) -> list[str]:
    """Check every run file, then write the changed resolved files.

    Check every run under every profile (:func:`check_all`), then write ``<outdir>/<stem>.yaml`` for
    ``profile`` (:func:`write_all`): nothing is written unless all pass. Returns the stems rewritten."""
    return write_all(check_all(profile, params_dir, probe=probe)[profile], profile, outdir)


def check_all(
    profile: str, params_dir: Path | None = None, *, probe: bool = True
) -> dict[str, dict[Run, dict[str, Any]]]:
    """Every run resolved under every profile: ``{profile name: {run: values}}``.

    One bad file stops all, naming the key and the file. With ``probe``, every ``scheduler`` address of
    ``profile``'s runs must answer as a dask scheduler (:func:`rules.probe_scheduler`, seconds at most)."""
    names = profiles(params_dir)
    if profile not in names:
        raise ParamsError(
            f"unknown profile {profile!r}; profiles: {', '.join(names)} (files params/profiles/*.yaml)"
        )
    resolved: dict[str, dict[Run, dict[str, Any]]] = {name: {} for name in names}
    for run in runs(params_dir):
        for name in names:
            resolved[name][run] = resolve(run.params_file, name, params_dir=params_dir)
    if probe:
        check_schedulers(resolved[profile])
    return resolved


def write_all(chosen: dict[Run, dict[str, Any]], profile: str, outdir: Path | str) -> list[str]:
    """Write ``<outdir>/<stem>.yaml`` of each run's values for ``profile``, only where the content changed.

    So Make rebuilds only those chapters. Returns the stems rewritten."""
    texts = {run.stem: _resolved_text(run.params_file, profile, values) for run, values in chosen.items()}
    return [stem for stem, text in texts.items() if _write_if_changed(Path(outdir) / f"{stem}.yaml", text)]


def check_schedulers(resolved: dict[Run, dict[str, Any]], timeout: float = rules.PROBE_TIMEOUT) -> None:
    """:class:`ParamsError` naming the key and the file unless every non-empty ``scheduler`` answers."""
    answers: dict[str, str | None] = {}
    for run, values in resolved.items():
        address = values.get("scheduler") or ""
        if address:
            if address not in answers:
                answers[address] = rules.probe_scheduler(address, timeout)
            if answers[address]:
                raise ParamsError(
                    f"{paths.relative(run.params_file)}: scheduler = {address!r}: {answers[address]}"
                )


def _write_if_changed(output: Path, text: str) -> bool:
    if output.exists() and output.read_text() == text:
        return False
    files.atomic_write(output, text)
    return True


def thesis_values(table: str | None = None, params_dir: Path | None = None) -> dict[str, Any]:
    """The thesis's published numbers: :func:`sarl_lib.thesis.thesis_values` (kept here for the notebooks),
    errors as :class:`ParamsError`."""
    try:
        return thesis.thesis_values(table, params_dir)
    except thesis.DataFileError as exc:
        raise ParamsError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    """``python -m sarl_lib.runs.params resolve FILE --profile P --output OUT`` | ``check`` | ``runs`` |
    ``resolve-all --profile P --outdir DIR [--estimate REPORT [--confirm]]`` (:mod:`~sarl_lib.runs.estimate`).
    """
    parser = argparse.ArgumentParser(prog="python -m sarl_lib.runs.params")
    sub = parser.add_subparsers(dest="cmd", required=True)
    res = sub.add_parser("resolve", help="check a run file and write the YAML papermill reads")
    res.add_argument("params_file")
    res.add_argument("--profile", default=FULL)
    res.add_argument("--output", required=True)
    chk = sub.add_parser("check", help="check every run file under every profile")
    chk.add_argument("--profile", action="append")
    sub.add_parser("runs", help="print the stem of every run (report/<stem>.ipynb)")
    rall = sub.add_parser("resolve-all", help="check every run and write OUTDIR/<stem>.yaml where it changed")
    rall.add_argument("--profile", default=FULL)
    rall.add_argument("--outdir", required=True)
    rall.add_argument(
        "--estimate", metavar="REPORT", help="first the run's cost from REPORT/logs (see estimate)"
    )
    rall.add_argument(
        "--confirm", action="store_true", help="with --estimate: start a run of more than a day"
    )
    args = parser.parse_args(argv)
    try:
        if args.cmd == "resolve":
            write_resolved(args.params_file, args.profile, args.output)
        elif args.cmd == "resolve-all":
            resolved = check_all(args.profile)
            if args.estimate is not None:
                found = {name: list(by_run.values()) for name, by_run in resolved.items()}
                stop = estimate.announce(
                    estimate.estimate(args.profile, found, Path(args.estimate)), args.confirm
                )
                if stop:
                    return stop
            changed = write_all(resolved[args.profile], args.profile, args.outdir)
            print(
                f"parameters: {len(runs())} runs checked under {len(profiles())} profiles; "
                f"{len(changed)} resolved files for {args.profile!r} changed"
            )
        elif args.cmd == "check":
            for run in runs():
                for prof in args.profile or profiles():
                    resolve(run.params_file, prof)
            check_schedulers(
                {run: resolve(run.params_file, p) for run in runs() for p in args.profile or ["full"]}
            )
        else:
            print(" ".join(r.stem for r in runs()))
    except ParamsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
