"""The scripted rating window both window benchmarks drive (``bench_rating``, ``bench_compare``)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from sarl_lib.experts import ExpertConfig, SimulatedHumanExpert
from sarl_lib.rating import launch


def scripted_window(prefix: str, protocol: str, n_updates: int, feedback: str = "ratings"):
    """A new session's window in a temporary folder (no double-click guard), the simulated rater that
    answers it and the rater's generator: ``(window, rater, rng)``."""
    folder = Path(tempfile.mkdtemp(prefix=prefix))
    w = launch.open_rating(
        "bench",
        protocol,
        n_updates=n_updates,
        feedback=feedback,
        ratings_dir=folder,
        double_click_guard=0.0,
        results_folder=folder / "results",
    )
    rater = SimulatedHumanExpert(w.cfg.task, ExpertConfig(kind="simulated_human", sigma=0.3))
    return w, rater, np.random.default_rng(0)


def field_seconds(w, before: str, after: str) -> float:
    """The seconds the window takes to act when its field's text goes from ``before`` to ``after`` (Enter
    after a typed rating, or a key typed into the empty field): the kernel's share of the next query."""
    w.keys.value = before
    start = time.perf_counter()
    w.keys.value = after
    return time.perf_counter() - start
