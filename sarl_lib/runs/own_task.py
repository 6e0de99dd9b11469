"""Run both SARL learners on a task of ``params/tasks/`` (docs/your-own-task.md).

``python -m sarl_lib.runs.own_task <task> [--profile tiny|quick|full] [--experiment viapoint_computer]``,
or as a notebook: ``make chapter CH=tasks/<task>`` executes ``notebooks/own_task.ipynb`` (its parameters
written by ``--params-out``) into ``report/tasks/<task>.ipynb``.

The learners, the computer expert and the trial counts are those of a chapter-6 experiment's parameter
file (``params/ch6_experiments/<experiment>.yaml``, resolved for the profile by
:func:`sarl_lib.runs.params.resolve`; built by :func:`sarl_lib.runs.chapter6.method_config` and
:func:`~sarl_lib.runs.chapter6.method_expert`); only the task differs: :class:`~sarl_lib.tasks.TaskConfig`
with ``spec=<task>``, whose return the expert rates (:func:`sarl_lib.tasks.spec_return`,
:func:`~sarl_lib.tasks.spec_segment_returns`). Trials go through the trial cache like every run (the task
file's name is in the config, hence in the cache key; an edited file under the same name needs
``make clean`` or another name).

Prints, per learner, the final noiseless rollout's distance to each viapoint at its sample (mean and
standard deviation over trials, metres), the plane SSE if the task has a plane, the queries asked and the
rollouts used; and writes the same to ``report/own-tasks/<task>-<profile>.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sarl_lib import files, paths, tasks
from sarl_lib.runs import chapter6, params, trials


def summary(spec: tasks.TaskSpec, results) -> dict[str, Any]:
    """Over trials: final rollouts' distance to each viapoint and plane SSE (mean, std); queries, rollouts."""
    final = np.stack([r.final_traj for r in results])  # (n_trials, 800, 2)
    out: dict[str, Any] = {"n_trials": len(results)}
    for i, (x, y, sample) in enumerate(spec.viapoints):
        d = np.linalg.norm(final[:, sample - 1, :] - np.asarray((x, y)), axis=-1)
        out[f"viapoint_{i + 1}_distance_m"] = {"mean": float(d.mean()), "std": float(d.std(ddof=0))}
    if spec.plane is not None:
        x, first, last = spec.plane
        sse = np.sum((final[:, first - 1 : last, 0] - x) ** 2, axis=-1)
        out["plane_sse_m2"] = {"mean": float(sse.mean()), "std": float(sse.std(ddof=0))}
    out["n_queries_mean"] = float(np.mean([r.n_queries for r in results]))
    out["n_rollouts_mean"] = float(np.mean([r.n_rollouts for r in results]))
    return out


def run(name: str, profile: str = "tiny", experiment: str = "viapoint_computer") -> dict[str, Any]:
    """Both learners on task file ``name`` with ``experiment``'s settings under ``profile``; the summary."""
    return run_results(name, profile, experiment)[0]


def run_results(name: str, profile: str = "tiny", experiment: str = "viapoint_computer"):
    """:func:`run`'s summary and the trials behind it: ``(summary, {kind: [TrialResult, ...]})``, kind
    "single" / "multi" (:data:`sarl_lib.runs.chapter6.LABEL`)."""
    spec = tasks.load_task(name)
    p = params.resolve(paths.PARAMS / "ch6_experiments" / f"{experiment}.yaml", profile)
    task_cfg = tasks.TaskConfig(task="viapoint" if spec.plane is None else "viapoint_viaplane", spec=name)
    out: dict[str, Any] = {"task": name, "title": spec.title, "profile": profile, "experiment": experiment}
    kept = {}
    for kind, label in chapter6.LABEL.items():
        cfg = chapter6.method_config(kind, task_cfg, p, variance_features=False)
        expert = chapter6.method_expert(kind, task_cfg, p, who=p["expert"])
        got = trials.run_trials(
            cfg,
            expert,
            n_trials=p["n_trials"],
            master_seed=p["master_seed"],
            name=f"{name} {label}",
            n_jobs=p["n_jobs"],
        )
        out[kind], kept[kind] = summary(spec, got.results), list(got.results)
    return out, kept


def write_summary(out: dict[str, Any]) -> Path:
    """Write :func:`run`'s summary to ``report/own-tasks/<task>-<profile>.json``; the path."""
    folder = paths.ensure(paths.report_dir() / "own-tasks")
    return files.write_json(folder / f"{out['task']}-{out['profile']}.json", out)


def write_params(name: str, profile: str, experiment: str, path: str | Path) -> Path:
    """Check the task file, the profile and the experiment, then write the notebook's parameters
    (``task_file``, ``profile``, ``experiment``) to ``path`` (YAML) for ``make chapter CH=tasks/<name>``."""
    tasks.load_task(name)
    params.resolve(paths.PARAMS / "ch6_experiments" / f"{experiment}.yaml", profile)
    text = f"task_file: {name}\nprofile: {profile}\nexperiment: {experiment}\n"
    return files.atomic_write(paths.ensure(Path(path).parent) / Path(path).name, text)


def _line(label: str, s: dict[str, Any]) -> str:
    parts = [
        f"{k.replace('_', ' ')} {v['mean']:.4g} +- {v['std']:.2g}"
        for k, v in s.items()
        if isinstance(v, dict)
    ]
    return (
        f"{label:>9}: {', '.join(parts)}; queries {s['n_queries_mean']:.1f}, rollouts "
        f"{s['n_rollouts_mean']:.0f} ({s['n_trials']} trials)"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sarl_lib.runs.own_task", description=__doc__.splitlines()[0])
    ap.add_argument("task", help="a task file of params/tasks/ (its stem, e.g. viapoint_400)")
    ap.add_argument("--profile", default="tiny", help="params/profiles/<profile>.yaml (default tiny)")
    ap.add_argument("--experiment", default="viapoint_computer", help="chapter-6 run whose settings are used")
    ap.add_argument("--params-out", help="only check, and write the notebook's parameters to this YAML file")
    a = ap.parse_args(argv)
    try:
        if a.params_out:
            written = write_params(a.task, a.profile, a.experiment, a.params_out)
            print(f"parameters of task {a.task}: {paths.relative(written)}")
            return 0
        out = run(a.task, a.profile, a.experiment)
    except (tasks.TaskFileError, params.ParamsError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"task {a.task}: {out['title']} (profile {a.profile}, settings of {a.experiment})")
    for kind, label in chapter6.LABEL.items():
        print(_line(label, out[kind]))
    where = write_summary(out)
    print(f"written to {paths.relative(where)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
