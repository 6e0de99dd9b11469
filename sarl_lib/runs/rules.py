"""The type and range of every notebook parameter, and the check of a dask scheduler address.

:data:`RULES` has one entry per parameter name used by any notebook's ``parameters`` cell (a test checks
that none is missing): the rule returns None for a good value or says what is wrong. Numbers must be finite
and within sensible bounds (a run of 10**12 trials is a typo, not a plan); strings are one of a set of
choices, an address, a name or a path. A boolean parameter needs no rule (its type is its range); any other
parameter without a rule is refused, so a new one cannot slip in unchecked.
"""

from __future__ import annotations

import importlib
import math
import re
import socket
import subprocess
import sys
import typing
from typing import Any, Callable

from sarl_lib import thesis

Rule = Callable[[Any], "str | None"]

#: Largest number of trials, updates, rollouts, ... a run may ask for.
MAX_COUNT = 10_000
#: Largest seed (numpy SeedSequence takes any non-negative int; 2**63 keeps it in an int64).
MAX_SEED = 2**63 - 1
#: Largest worker count (n_jobs).
MAX_JOBS = 1024
#: Seconds a scheduler probe may take before the run is stopped.
PROBE_TIMEOUT = 5.0


def integer(low: int, high: int) -> Rule:
    def check(v: Any) -> str | None:
        ok = isinstance(v, int) and not isinstance(v, bool) and low <= v <= high
        return None if ok else f"must be an integer in [{low}, {high}]"

    return check


def real(low: float, high: float, *, low_open: bool = False) -> Rule:
    def check(v: Any) -> str | None:
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        ok = ok and (v > low if low_open else v >= low) and v <= high
        return None if ok else f"must be a finite number in {'(' if low_open else '['}{low:g}, {high:g}]"

    return check


def one_of(choices: Callable[[], typing.Iterable[str]]) -> Rule:
    def check(v: Any) -> str | None:
        allowed = tuple(choices())
        return None if v in allowed else f"must be one of {', '.join(map(repr, allowed))}"

    return check


def _n_jobs(v: Any) -> str | None:
    ok = isinstance(v, int) and not isinstance(v, bool) and (v == -1 or 1 <= v <= MAX_JOBS)
    return None if ok else f"must be -1 (all cores) or an integer in [1, {MAX_JOBS}]"


def _literal(cls_path: str, field: str) -> Callable[[], tuple[str, ...]]:
    """The choices of ``field``'s ``Literal`` type in class ``module:Class`` (read when checked)."""

    def choices() -> tuple[str, ...]:
        module, name = cls_path.split(":")
        cls = getattr(importlib.import_module(module), name)
        return typing.get_args(typing.get_type_hints(cls)[field])

    return choices


def _names(path: str) -> Callable[[], tuple[str, ...]]:
    """The keys of mapping ``module:NAME`` (read when checked, so the rules import no chapter module)."""

    def choices() -> tuple[str, ...]:
        module, name = path.split(":")
        return tuple(getattr(importlib.import_module(module), name))

    return choices


def _task_files() -> tuple[str, ...]:
    """The task files of ``params/tasks/`` (stems; read when checked, as :func:`_names` reads its mapping)."""
    folder = importlib.import_module("sarl_lib.tasks").TASKS_DIR
    return tuple(sorted(p.stem for p in folder.glob("*.yaml")))


def _protocols(reward: str | None = None, *, manual_only: bool = False) -> Callable[[], tuple[str, ...]]:
    """The protocol names a parameter may take.

    Protocol names: the manual ones (``thesis.yaml``) and, unless ``manual_only``, the original computer-
    expert protocols they mirror (file stem without ``_manual.m``); only those of ``reward`` if given."""

    def choices() -> tuple[str, ...]:
        found = [p for p in thesis.MANUAL_PROTOCOLS.values() if reward is None or p.reward == reward]
        names = [p.name for p in found]
        if not manual_only:
            names += [p.original.removesuffix("_manual.m") for p in found]
        return tuple(dict.fromkeys(names))

    return choices


_ADDRESS = re.compile(
    r"(?:(?P<scheme>tcp|tls)://)?(?P<host>[A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(?P<port>\d{1,5})"
)
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}")


def _ablations() -> tuple[str, ...]:
    return tuple(importlib.import_module("sarl_lib.runs.chapter10").BY_NAME)


def _computer_cells() -> tuple[str, ...]:
    """Chapter 10's cells: "<computer-expert experiment> <single | multi>"."""
    return tuple(f"{e} {k}" for e, s in thesis.SECTIONS.items() if not s.human for k in ("single", "multi"))


def scheduler_address(v: Any) -> str | None:
    """ "" (local workers) or ``[tcp://|tls://]host:port`` with a port in 1..65535."""
    if v == "":
        return None
    match = _ADDRESS.fullmatch(v) if isinstance(v, str) else None
    if not match or not 1 <= int(match["port"]) <= 65535:
        return 'must be "" (local workers) or a dask scheduler address such as "tcp://host:8786"'
    return None


def _session_name(v: Any) -> str | None:
    ok = isinstance(v, str) and (v == "" or _NAME.fullmatch(v) is not None)
    return None if ok else "must be \"\" or a name of letters, digits, '_', '.', '-' (at most 64)"


def _folder(v: Any) -> str | None:
    ok = isinstance(v, str) and "\0" not in v and len(v) <= 4096
    return None if ok else 'must be a folder path ("": the default)'


COUNT = integer(1, MAX_COUNT)
SEED = integer(0, MAX_SEED)
WEIGHT = real(0.0, 1e3)
NOISE = real(0.0, 1e3)
TASKS = one_of(_literal("sarl_lib.tasks:TaskConfig", "task"))
NOISES = one_of(_literal("sarl_lib.experts:ExpertConfig", "noise"))

#: The rule of every notebook parameter (bools need none), by name.
RULES: dict[str, Rule] = {
    "profile": lambda v: None,  # set by the resolver, checked against params/profiles there
    "n_trials": COUNT,
    "baseline_n_trials": COUNT,
    "n_updates": integer(1, 1000),
    "n_initial": integer(1, 100),
    "n_examples": integer(1, 100),
    "n_held_out": COUNT,
    "n_rated": COUNT,
    "n_rollouts": integer(1, 100_000),
    "n_restarts": integer(0, 100),
    "gp_max_iter": integer(1, 100_000),
    "n_jobs": _n_jobs,
    "master_seed": SEED,
    "baseline_master_seed": SEED,
    "seed": SEED,
    "w_point": WEIGHT,
    "w_plane": WEIGHT,
    "baseline_w_point": WEIGHT,
    "baseline_w_plane": WEIGHT,
    "sigma_expert": NOISE,
    "sigma_single": NOISE,
    "sigma_multi": NOISE,
    "tol": real(0.0, 1e3, low_open=True),
    "tol_single": real(0.0, 1e3, low_open=True),
    "tol_multi": real(0.0, 1e3, low_open=True),
    "double_click_guard": real(0.0, 10.0),
    "task": TASKS,
    "expert": one_of(_literal("sarl_lib.experts:ExpertConfig", "kind")),
    "expert_noise": NOISES,
    "noise_single": NOISES,
    "noise_multi": NOISES,
    "experiment": one_of(lambda: thesis.SECTIONS),
    "protocol": one_of(_protocols(manual_only=True)),
    "protocol_single": one_of(_protocols("single")),
    "protocol_multi": one_of(_protocols("multi")),
    "scheduler": scheduler_address,
    "session": _session_name,
    "ratings_dir": _folder,
    # chapter 8
    "remedy_experiments": one_of(lambda: thesis.SECTIONS),
    "baseline_experiment": one_of(lambda: thesis.SECTIONS),
    "random_fractions": real(0.0, 0.95),
    "weight_floor": real(0.0, 1.0),
    "interrupt_probability": real(0.0, 1.0),
    "gp_max_evals": integer(2, 100_000),
    # chapter 9
    "feedback_experiments": one_of(lambda: thesis.SECTIONS),
    "feedback_variants": one_of(_names("sarl_lib.runs.chapter9:VARIANTS")),
    "target_distance": real(0.0, 1.0, low_open=True),
    "assumed_cost": real(0.0, 3600.0, low_open=True),
    # the rating notebook: comparisons beside ratings (chapter 9's feedback, LearnerConfig's)
    "feedback": one_of(_literal("sarl_lib.learner_config:LearnerConfig", "feedback")),
    "query_cost": real(0.0, 3600.0, low_open=True),
    # your own task (notebooks/own_task.ipynb): a file of params/tasks/
    "task_file": one_of(_task_files),
    # chapter 10
    "n_trials_flagged": integer(1, MAX_COUNT),
    "n_trials_other": integer(1, MAX_COUNT),
    "flagged_cells": one_of(_computer_cells),
    "other_cells": one_of(_computer_cells),
    "flagged_ablations": one_of(_ablations),
    "other_ablations": one_of(_ablations),
    "tol_factor": real(0.0, 100.0, low_open=True),
    "thesis_exploration_std": real(0.0, 1e4, low_open=True),
}


def problem(key: str, value: Any, default: Any) -> str | None:
    """What is wrong with ``value`` for parameter ``key`` (default ``default``), or None."""
    rule = RULES.get(key)
    if rule is None:
        return (
            None if isinstance(default, bool) else "has no range rule (add one to sarl_lib.runs.rules.RULES)"
        )
    for item in value if isinstance(value, list) else [value]:
        found = rule(item)
        if found:
            return found
    return None


# -- the scheduler, reached ----------------------------------------------------------------------------
_PROBE = """
import sys
from distributed import Client
try:
    with Client(sys.argv[1], timeout=float(sys.argv[2]), set_as_default=False) as client:
        client.scheduler_info()
except BaseException as exc:
    print(f"{type(exc).__name__}: {exc}"[:300])
    sys.exit(1)
"""


def probe_scheduler(address: str, timeout: float = PROBE_TIMEOUT) -> str | None:
    """None if a dask scheduler answers at ``address`` within about ``timeout`` seconds, else what went
    wrong. A TCP connection is tried first; the dask handshake then runs in a child process (killed after
    the timeout), so an endpoint that is not a dask scheduler can neither hang nor exhaust this process."""
    match = _ADDRESS.fullmatch(address)
    if not match:
        return "not an address"
    host = match["host"].strip("[]")
    try:
        socket.create_connection((host, int(match["port"])), timeout=timeout).close()
    except OSError as exc:
        return f"nothing answers at {host}:{match['port']} ({exc.strerror or exc})"
    target = address if match["scheme"] else f"tcp://{address}"
    try:
        out = subprocess.run(
            [sys.executable, "-c", _PROBE, target, str(timeout)],
            capture_output=True,
            text=True,
            timeout=timeout + 6,
        )
    except subprocess.TimeoutExpired:
        return f"no dask scheduler answered within {timeout:g} s"
    if out.returncode:
        return f"not a dask scheduler ({out.stdout.strip() or out.stderr.strip()[-200:] or 'no answer'})"
    return None
