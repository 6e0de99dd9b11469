"""A finished session's results: its table and its files.

The chapter-6 table (HTML) and the files written at its end.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from sarl_lib import files, paths, tasks
from sarl_lib.rating.plots import figure_png, final_figure, progress_figure
from sarl_lib.rating.replay import results_summary
from sarl_lib.records import Validation

#: The learning-curve entries a session's results file keeps (per policy update).
CURVE_KEYS = (
    "iteration",
    "n_queries",
    "n_rollouts",
    "true_return",
    "viapoint_distance",
    "viaplane_sse",
    "model_return",
    "model_std",
)


def final_title(session: str, result, task: str) -> str:
    """Title of a session's final figure: its chapter-6 measures."""
    parts = [f"distance to the viapoint {result.viapoint_distance:.2e} m"]
    if task == "viapoint_viaplane":
        parts.append(f"viaplane SSE {result.viaplane_sse:.2e} m\u00b2")
    parts.append(f"{result.n_queries} queries")
    return f"Session {session}: final noiseless rollout \u00b7 " + " \u00b7 ".join(parts)


def results_table_html(summary: dict[str, Any], task: str) -> str:
    """The chapter-6 measures of one session as an HTML table.

    Thesis Tables 6-3, 6-5, 6-7.
    """
    rows = [("Distance viapoint", f"{summary['viapoint_distance']:.2e}", "m")]
    if task == "viapoint_viaplane":
        rows.append(("SSE viaplane", f"{summary['viaplane_sse']:.2e}", "m\u00b2"))
    rows += [
        ("Initial number expert queries", str(summary["n_initial_queries"]), "-"),
        ("Number expert queries (incl. initial)", str(summary["n_queries"]), "-"),
        ("Rollouts simulated", str(summary["n_rollouts"]), "-"),
    ]
    per = ", ".join(f"{k}: {v}" for k, v in summary["queries_per_segment"].items())
    body = "".join(
        f"<tr><td style='text-align:left;padding:2px 12px 2px 0'>{html.escape(a)}</td>"
        f"<td style='text-align:right;padding:2px 12px'><b>{b}</b></td><td>{c}</td></tr>"
        for a, b, c in rows
    )
    return (
        f"<table style='border-collapse:collapse;font-size:13px'><tr><th style='text-align:left'>Measure</th>"
        f"<th style='text-align:right;padding:2px 12px'>value</th><th>unit</th></tr>{body}</table>"
        f"<div style='font-size:12px;color:#555'>queries: {html.escape(per)}</div>"
    )


def save_results(session: str, result, *, folder: str | Path | None = None) -> dict[str, Path]:
    """Write a session's results: ``<report>/sessions/<session>.json`` and its figures (PNG).

    The interactive window (at the end) and the headless replay (``interactive=False``) both call this, so
    they write the same files. Returns the paths written.
    """
    folder = paths.ensure(Path(folder) if folder else paths.report_dir() / "sessions")
    cfg = result.config
    task = cfg["task"]["task"]
    summary = results_summary(result)
    record = {
        "session": session,
        "config": cfg,
        "results": summary,
        "final_p300": [float(v) for v in result.final_traj[tasks.VIAPOINT_SAMPLE - 1]],
        "learning_curve": [_curve_entry(h) for h in result.history],
        "queries": list(result.queries),
    }
    out = {
        "json": folder / f"{session}.json",
        "trajectory": folder / f"{session}-trajectory.png",
        "progress": folder / f"{session}-progress.png",
    }
    files.write_json(out["json"], record)
    files.atomic_write(
        out["trajectory"],
        figure_png(final_figure(result.final_traj, task=task, title=final_title(session, result, task))),
    )
    files.atomic_write(
        out["progress"],
        figure_png(
            progress_figure(result.history, result.queries, task=task, n_updates=cfg["pibb"]["n_updates"])
        ),
    )
    return out


def _curve_entry(h: Validation) -> dict[str, Any]:
    """The :data:`CURVE_KEYS` of one validation record.

    A model value the run has not (None) is left out.
    """
    return {k: getattr(h, k) for k in CURVE_KEYS if getattr(h, k) is not None}
