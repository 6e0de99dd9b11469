"""What the reward model learned during a run.

Its return against a reference per policy update (thesis Figs. 6-5 / 6-6 and the human-expert figures), and
each segment GP's mean over its inputs (thesis Fig. 6-7).

Both read the learner's records (:mod:`sarl_lib.records`): ``history`` (:class:`~sarl_lib.records.Validation`)
and ``queries`` (:class:`~sarl_lib.records.RatedQuery`), as kept in :class:`sarl_lib.learner.TrialResult`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from matplotlib.ticker import MaxNLocator

from sarl_lib import gp, reward_models, tasks
from sarl_lib.figures import style
from sarl_lib.figures.style import METHOD_COLOURS, RATED_COLOUR
from sarl_lib.records import RatedQuery, Validation


def _band(ax, x, mean, std, colour: str, *, band: bool) -> None:
    """Model mean, and with ``band`` ± its predictive std.

    Drawn in the model's colour.
    """
    if band:
        ax.fill_between(
            x, mean - std, mean + std, color=colour, alpha=0.25, lw=0, label="std reward model return"
        )
    ax.plot(x, mean, color=colour, lw=1.6, label="reward model return")


def _reference_values(history: Sequence[Validation], reference, segmented: bool) -> np.ndarray | None:
    """``(n,)`` or ``(n, 4)`` reference values of :func:`convergence_figure` (None: no reference line)."""
    if reference is None:
        return None
    if isinstance(reference, str):
        if reference != "true":
            raise ValueError(f"reference must be 'true', an array or None; got {reference!r}")
        return np.array([h.true_segment_returns if segmented else h.true_return for h in history], float)
    values = np.asarray(reference, float)
    if values.shape != ((len(history), tasks.N_SEGMENTS) if segmented else (len(history),)):
        raise ValueError(
            f"reference has shape {values.shape}; need one value per history entry"
            f"{' and segment' if segmented else ''}"
        )
    return values


def convergence_figure(
    history: Sequence[Validation],
    *,
    queries: Sequence[RatedQuery] | None = None,
    segmented: bool = False,
    reference="true",
    reference_label: str = "true return",
    show_ratings: bool = False,
    ratings_label: str = "expert ratings",
    ylim: tuple[float, float] | None = None,
    title: str | None = None,
):
    """Model return of the validation rollout against a reference, per update.

    The reward model's return (± predictive std) against a reference, per policy update (thesis Figs. 6-5 /
    6-6, the original's ``convergence_*`` figures, facts §7.3).

    ``history`` is :attr:`sarl_lib.learner.TrialResult.history` (one entry per update k, recorded before
    the update's sampling, plus the final one). With ``segmented`` (multi GP) there is one panel per
    segment, otherwise one panel for the whole return. ``queries`` (:attr:`TrialResult.queries`) marks each
    active query at the first entry whose model contains it (a query of ``iteration`` i is in the model
    from entry i on).

    Parameters
    ----------
    reference : "true" (the hand-coded return of each validation rollout, from ``history``), an array
        ``(n_entries,)`` / ``(n_entries, 4)`` of other values (e.g. an expert's noise-free rating of each
        validation rollout: the human-expert figures 6-10, 6-11, 6-20, 6-21, 6-29, 6-30), or None for no
        reference line (a person's session).
    reference_label : legend label of the reference line.
    show_ratings, ratings_label : scatter each rating of ``queries`` at its ``iteration`` (in its segment's
        panel), as the original's manual plots.
    """
    k = np.array([h.iteration for h in history], float)
    ref = _reference_values(history, reference, segmented)
    n_panels = tasks.N_SEGMENTS if segmented else 1
    fig, axes = style.subplots(
        2 if segmented else 1,
        2 if segmented else 1,
        height=7.0 if segmented else 4.2,
        squeeze=False,
        sharex=True,
    )
    axes = axes.ravel()
    colour = METHOD_COLOURS["multi" if segmented else "single"]
    keys = ("model_segment_returns", "model_segment_std") if segmented else ("model_return", "model_std")
    means, stds = (
        np.array([getattr(h, key) for h in history], float).reshape(len(history), n_panels) for key in keys
    )
    refs = None if ref is None else ref.reshape(len(history), n_panels)
    panel_queries = [[q for q in (queries or ()) if not segmented or q.segment == p] for p in range(n_panels)]
    flat = [_flat(panel_queries[p], None if refs is None else refs[:, p]) for p in range(n_panels)]
    for p, ax in enumerate(axes[:n_panels]):
        _band(ax, k, means[:, p], stds[:, p], colour, band=not flat[p])
        if refs is not None:
            ax.plot(k, refs[:, p], color=style.REFERENCE_COLOUR, lw=1.6, label=reference_label)
        n_active = _mark_queries(ax, panel_queries[p], ratings_label if show_ratings else None)
        queries_text = f"{n_active} active quer{'y' if n_active == 1 else 'ies'}"
        ax.set_title(
            f"{f'segment {p + 1}: ' if segmented else ''}{queries_text}"
            + (" (every rating equal: no band)" if flat[p] else "")
        )
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.set_ylabel("return")
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    _flat_limits(axes[:n_panels], flat, means, refs)
    for ax in axes[-2:] if segmented else axes:
        ax.set_xlabel("policy update (validation rollout)")
    style.figure_legend(fig, axes[:n_panels])
    if title:
        fig.suptitle(title)
    return fig


def _flat(queries: Sequence[RatedQuery], ref: np.ndarray | None) -> bool:
    """Whether a panel's ratings are all equal (and its reference constant).

    A GP fitted to them has a near-zero predictive std that would fill the panel as a band on a ~1e-6 axis.
    """
    ratings = np.array([q.rating for q in queries], float)
    return ratings.size > 0 and np.ptp(ratings) == 0 and (ref is None or np.ptp(ref) == 0)


def _flat_limits(axes, flat: Sequence[bool], means: np.ndarray, refs: np.ndarray | None) -> None:
    """Give the flat panels the y-range of the others.

    Centred on their own mean, not a ~1e-6 axis.
    """
    values = [
        means[:, p] if refs is None else np.concatenate([means[:, p], refs[:, p]])
        for p in range(len(flat))
        if not flat[p]
    ]
    half = max([0.5 * float(np.ptp(v)) for v in values] + [1e-3])
    for p, ax in enumerate(axes):
        if flat[p]:
            centre = float(np.mean(means[:, p]))
            ax.set_ylim(centre - half, centre + half)


def _mark_queries(ax, queries: Sequence[RatedQuery], ratings_label: str | None) -> int:
    """Ticks at the active queries' iterations; returns their number.

    With ``ratings_label`` every rating is also drawn as a circle.
    """
    active = [q for q in queries if q.iteration > 0]
    if active:
        its = np.array([q.iteration for q in active], float)
        ax.plot(
            its,
            np.full(len(its), 0.02),
            "|",
            color="k",
            ms=10,
            mew=1.2,
            transform=ax.get_xaxis_transform(),
            label="active query",
        )
    if ratings_label is not None and queries:
        ax.scatter(
            [q.iteration for q in queries],
            [q.rating for q in queries],
            s=16,
            facecolors="none",
            edgecolors=style.RATED_COLOUR,
            linewidths=0.9,
            zorder=4,
            label=ratings_label,
        )
    return len(active)


def expert_convergence_figure(
    history: Sequence[Validation],
    queries: Sequence[RatedQuery],
    *,
    segmented: bool,
    expert_returns: np.ndarray | None,
    reference_label: str,
    ratings_label: str,
    title: str | None = None,
):
    """:func:`convergence_figure` of a human-expert run, ratings scattered.

    The model against ``expert_returns`` (None: no reference line), with the expert's ratings scattered
    (thesis Figs. 6-10, 6-11, 6-20, 6-21, 6-29, 6-30).
    """
    return convergence_figure(
        history,
        queries=queries,
        segmented=segmented,
        reference=expert_returns,
        reference_label=reference_label,
        show_ratings=True,
        ratings_label=ratings_label,
        title=title,
    )


def surface_grid(X: np.ndarray, steps: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Grid axes over the first two inputs of ``X (n, D)``.

    Facts §7.3: [min - range, max + range] of the rated points with step range / ``steps`` per axis (3 * steps
    + 1 points).
    """
    X = np.asarray(X, float)[:, :2]
    lo, hi = X.min(axis=0), X.max(axis=0)
    rng = hi - lo
    rng = np.where(rng > 0, rng, np.maximum(np.abs(lo), 1e-3) * 0.1)
    return tuple(np.linspace(lo[d] - rng[d], hi[d] + rng[d], 3 * steps + 1) for d in range(2))


def reward_surfaces_figure(
    model: reward_models.MultiGPModel,
    *,
    task: str = "viapoint",
    queries: Sequence[RatedQuery] | None = None,
    steps: int = 100,
    title: str | None = None,
):
    """Each segment GP's posterior mean over (mean x, mean y).

    With the rated rollouts (thesis Fig. 6-7; facts §7.3: grid [min - range, max + range] of the rated points,
    step range / 100, variance features set to 0, flat view with a colour bar).

    Rated rollouts are circles in the rated colour: open for the initial demonstrations D_0, filled for the
    active queries (``queries`` = :attr:`TrialResult.queries`, in rating order, tells them apart; without it
    all are open).
    The viapoint '+' is drawn in the segment that holds its sample; for the viaplane task the plane
    x = 0.5 m is dashed in the segment of the plane samples.
    """
    if not isinstance(model, reward_models.MultiGPModel):
        raise ValueError(
            f"reward surfaces need a MultiGPModel (one 2-D input per segment); got {type(model).__name__}"
        )
    fig, axes = style.subplots(2, 2, height=9.0)
    for s, (ax, g) in enumerate(zip(axes.ravel(), model.gps)):
        its = [q.iteration for q in (queries or ()) if q.segment == s]
        active = np.array(its, float) > 0 if len(its) == len(g.X) else np.zeros(len(g.X), bool)
        _surface(fig, ax, g, steps)
        _rated_points(ax, g.X, active)
        _segment_references(ax, s, task)
        ax.set_title(f"segment {s + 1}: {int((~active).sum())} initial, {int(active.sum())} active ratings")
        ax.set_xlabel(f"mean x of segment {s + 1} [m]")
        ax.set_ylabel(f"mean y of segment {s + 1} [m]")
    style.figure_legend(fig, axes.ravel())
    if title:
        fig.suptitle(title)
    return fig


def _surface(fig, ax, g, steps: int) -> None:
    """A segment GP's posterior mean over its grid, with a colour bar.

    The grid is :func:`surface_grid` of its inputs; variance inputs are 0.
    """
    gx, gy = surface_grid(g.X, steps)
    XX, YY = np.meshgrid(gx, gy)
    grid = np.zeros((XX.size, g.X.shape[1]))
    grid[:, 0], grid[:, 1] = XX.ravel(), YY.ravel()
    mean = gp.predict(g.post, grid, noise=False)[0].reshape(XX.shape)
    step_x, step_y = gx[1] - gx[0], gy[1] - gy[0]
    image = ax.imshow(
        mean,
        origin="lower",
        aspect="auto",
        cmap="viridis",
        interpolation="nearest",
        extent=(gx[0] - step_x / 2, gx[-1] + step_x / 2, gy[0] - step_y / 2, gy[-1] + step_y / 2),
    )
    fig.colorbar(image, ax=ax, label="GP mean (segment return)")


def _rated_points(ax, X: np.ndarray, active: np.ndarray) -> None:
    """The rated inputs: open circles for D_0, filled for active queries.

    ``X (n, D)`` and ``active (n,)``.
    """
    ax.plot(
        X[~active, 0],
        X[~active, 1],
        "o",
        mfc="none",
        mec=RATED_COLOUR,
        ms=6,
        mew=1.2,
        linestyle="none",
        label="initial demonstrations",
    )
    if active.any():
        ax.plot(
            X[active, 0],
            X[active, 1],
            "o",
            color=RATED_COLOUR,
            mec="k",
            ms=6,
            linestyle="none",
            label="active queries",
        )


def _segment_references(ax, s: int, task: str) -> None:
    """The viapoint and viaplane in the segments that hold them.

    The viapoint '+' in the segment of its sample; the viaplane x = 0.5 m in the plane's segment.
    """
    if s == tasks.segment_of(tasks.VIAPOINT_SAMPLE):
        ax.plot(
            *tasks.VIAPOINT,
            marker="+",
            color=style.VIAPOINT_COLOUR,
            ms=16,
            mew=2.5,
            linestyle="none",
            label="viapoint",
        )
    if task == "viapoint_viaplane" and s == tasks.segment_of(tasks.PLANE_SAMPLES[0]):
        ax.axvline(tasks.PLANE_X, color=style.VIAPLANE_COLOUR, ls="--", lw=1.5, label="viaplane x = 0.5")
