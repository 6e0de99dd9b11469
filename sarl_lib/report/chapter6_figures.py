"""The figures of one chapter-6 experiment, saved under ``report/figures``.

Each takes the experiment's :class:`sarl_lib.runs.chapter6.Run` (and its record where it shows the typical
trial) and has the thesis's figure number in its name (``fig-6-N-<kind>``)."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from sarl_lib.figures import convergence, curves, style, trajectories
from sarl_lib.figures.rater import rater_figure
from sarl_lib.rating.compare import REFERENCE_LABELS
from sarl_lib.report.chapter6 import rater_comparisons, typical
from sarl_lib.runs import measures
from sarl_lib.runs.chapter6 import LABEL, Run


def draw_trajectories(run: Run) -> list[str]:
    """Figs. 6-N, 6-N+1: final trajectories of each SARL method, mean ± std over trials, PI^BB beside."""
    names = []
    for kind in LABEL:
        n = len(run.results[kind])
        groups = {
            f"SARL {LABEL[kind]} ({n} trial{'s' * (n > 1)}{run.tag(kind)})": np.stack(
                [r.final_traj for r in run.results[kind]]
            ),
            f"PI^BB RL ({len(run.baseline)} trials)": run.baseline.final_trajs(),
        }
        fig = trajectories.trajectory_summary(
            groups,
            run.task,
            colours=dict(zip(groups, (style.METHOD_COLOURS[kind], style.METHOD_COLOURS["pibb"]))),
            title=f"Fig. 6-{run.section.figures['trajectories-' + kind]}: {run.section.title.lower()}, "
            f"{LABEL[kind]} reward model",
        )
        names.append(run.section.figure_name(f"trajectories-{kind}"))
        trajectories.save(fig, names[-1])
    return names


def _expert_reference(run: Run, kind: str, trial):
    """The simulated rater's noise-free rating of each validation rollout (None for a person)."""
    if run.source[kind] != "simulated":
        return None
    ex, segmented = run.experts[kind], kind == "multi"
    return np.array(
        [
            [measures.noiseless_rating(ex, h.traj, s) for s in range(4)]
            if segmented
            else measures.noiseless_rating(ex, h.traj)
            for h in trial.history
        ]
    )


def draw_convergence(run: Run, record: Mapping[str, Any]) -> list[str]:
    """Figs. 6-N+2, 6-N+3: the reward model's return of each validation rollout against the true return
    (computer expert) or the expert's return, for the typical trial of each SARL method (``record``:
    :func:`sarl_lib.report.chapter6.record` of ``run``)."""
    names = []
    for kind, index in typical(record).items():
        trial, segmented, n = run.results[kind][index], kind == "multi", len(run.results[kind])
        number = run.section.figures[f"convergence-{kind}"]
        what = (
            f"trial {index} of {n} (median viapoint distance)" if n > 1 else f"trial {index} (the only one)"
        )
        if run.source[kind] == "computer":
            fig = convergence.convergence_figure(
                trial.history,
                queries=trial.queries,
                segmented=segmented,
                title=f"Fig. 6-{number}: {LABEL[kind]} reward model vs the true return\n{what}",
            )
        else:
            who = "simulated rater" if run.source[kind] == "simulated" else "human expert"
            fig = convergence.expert_convergence_figure(
                trial.history,
                trial.queries,
                segmented=segmented,
                expert_returns=_expert_reference(run, kind, trial),
                reference_label=f"expert return ({who}, noise-free)",
                ratings_label=f"ratings ({who})",
                title=f"Fig. 6-{number}: {LABEL[kind]} reward model vs the expert return\n"
                f"({'SIMULATED rater' if run.source[kind] == 'simulated' else who}), {what}",
            )
        names.append(run.section.figure_name(f"convergence-{kind}"))
        trajectories.save(fig, names[-1])
    return names


def draw_reward_surfaces(run: Run, record: Mapping[str, Any]) -> list[str]:
    """Fig. 6-N+4: the multi GP's segment models after learning (none with variance features: four inputs)."""
    if "reward-surfaces-multi" not in run.section.figures:
        return []
    index = typical(record)["multi"]
    fig = convergence.reward_surfaces_figure(
        run.results["multi"][index].model,
        task=run.task,
        queries=run.results["multi"][index].queries,
        title=f"Fig. 6-{run.section.figures['reward-surfaces-multi']}: the multi GP reward model after "
        "learning "
        f"(trial {index}{run.tag('multi')})",
    )
    name = run.section.figure_name("reward-surfaces-multi")
    trajectories.save(fig, name)
    return [name]


def _curves(trials, key: str) -> np.ndarray:
    return np.array([[getattr(h, key) for h in r.history] for r in trials], float)


def draw_learning_curves(run: Run) -> list[str]:
    """The viapoint distance (and viaplane SSE) of every update's validation rollout, mean ± std over
    trials."""
    keys = {"viapoint distance [m]": "viapoint_distance"}
    if run.task == "viapoint_viaplane":
        keys["viaplane SSE, samples 601-800 [m^2]"] = "viaplane_sse"
    panels = {
        label: {
            **{f"SARL {LABEL[k]}{run.tag(k)}": _curves(run.results[k], key) for k in LABEL},
            "PI^BB RL": run.baseline.curves(key),
        }
        for label, key in keys.items()
    }
    fig = curves.learning_curves(
        panels,
        ylabel="validation rollout",
        title=f"Section {run.section.section}: {run.section.title.lower()}",
    )
    name = f"ch6-{run.section.experiment}-learning-curves"
    trajectories.save(fig, name)
    return [name]


def draw_rater_comparison(run: Run, comparisons=None) -> list[str]:
    """Draw each recorded session's ratings against the simulated rater's.

    Per recorded session, its ratings against the noise-free simulated rater's of the same rollouts
    (``comparisons``: :func:`~sarl_lib.report.chapter6.rater_comparisons`, computed when not given); none
    where no session was recorded."""
    names = []
    for kind, comps in (rater_comparisons(run) if comparisons is None else comparisons).items():
        for c in comps:
            fig = rater_figure(
                c, reference_label=REFERENCE_LABELS[c.reference], same_scale=c.reference == "simulated_human"
            )
            names.append(f"ch6-{run.section.experiment}-rater-{kind}-{c.session}")
            trajectories.save(fig, names[-1])
    return names


def draw_figures(run: Run, record: Mapping[str, Any]) -> list[str]:
    """Every figure of the experiment; returns their names."""
    return [
        *draw_trajectories(run),
        *draw_convergence(run, record),
        *draw_reward_surfaces(run, record),
        *draw_learning_curves(run),
        *draw_rater_comparison(run),
    ]
