"""Figures of the reward model (sarl_lib.figures): the artists each figure must hold, on small fitted
models over synthetic trajectories, and the data helpers against the library functions they summarise."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.container import BarContainer, ErrorbarContainer

from sarl_lib import epd, features, gp, gp_search, pibb, seeding, tasks
from sarl_lib.experts import ComputerExpert, ExpertConfig
from sarl_lib.figures import acquisition, convergence, gp_fit, segments, trajectories
from sarl_lib.learner import Learner, LearnerConfig, run_trial
from sarl_lib.records import RatedQuery, Validation
from sarl_lib.report import model_inputs
from sarl_lib.reward_models import MultiGPModel, SingleGPModel, empty_model
from sarl_lib.runs import demonstrations, search_comparison, walkthrough

H = 10.0
VIA_SEG = tasks.segment_of(tasks.VIAPOINT_SAMPLE)


def smooth_trajs(rng, n):
    """Rollout-like trajectories ``(n, 800, 2)``: a straight path plus random smooth bumps."""
    t = np.linspace(0, 1, 800)
    base = np.stack([0.5 * t, 0.5 - 0.2 * t], axis=1)
    bumps = np.stack([np.sin(np.pi * t * (j + 1)) for j in range(3)], axis=1)
    return base[None] + np.einsum("tj,njd->ntd", bumps, rng.normal(0, 0.05, size=(n, 3, 2)))


def true_r(trajs):
    return np.asarray(tasks.true_return(trajs, tasks.TaskConfig(task="viapoint")), float)


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(5)
    demos, batch = smooth_trajs(rng, 14), smooth_trajs(rng, 8)
    return demos, true_r(demos) + rng.normal(0, 0.004, len(demos)), batch


@pytest.fixture(scope="module")
def single(data):
    demos, ratings, _ = data
    model = SingleGPModel.empty(False)
    for traj, r in zip(demos, ratings):
        model = model.add(traj, r)
    return model.refit(None, rng=np.random.default_rng(0), method="lbfgsb")


@pytest.fixture(scope="module")
def multi(data):
    """A multi-GP model: 10 'initial' points per segment, then 4 'active' ones in segment 2."""
    demos, ratings, _ = data
    model, queries = MultiGPModel.empty(False), []
    for i, traj in enumerate(demos[:10]):
        for s in range(4):
            model = model.add(traj, ratings[i] if s == VIA_SEG else 0.0, s)
            queries.append(rated(len(queries), i, s, 0))
    for i, traj in enumerate(demos[10:], start=10):
        model = model.add(traj, ratings[i], VIA_SEG)
        queries.append(rated(len(queries), i, VIA_SEG, i - 8))
    return model.refit(None, rng=np.random.default_rng(0), method="lbfgsb"), queries


def rated(query, rollout, segment, iteration, rating=0.0):
    """A :class:`RatedQuery` record (initial at iteration 0, chosen by EPD after)."""
    return RatedQuery(
        query,
        rollout,
        segment,
        iteration,
        rating,
        None if iteration == 0 else 0.5,
        "initial" if iteration == 0 else "acquisition",
    )


def lines_at_x(ax, x):
    """Vertical Line2D artists of ``ax`` at abscissa ``x``."""
    return [
        ln
        for ln in ax.get_lines()
        if len(set(np.atleast_1d(ln.get_xdata()))) == 1 and np.isclose(np.atleast_1d(ln.get_xdata())[0], x)
    ]


def close_all():
    plt.close("all")


# -- segments and features ----------------------------------------------------------------------------------
def test_segment_bounds_tile_the_trajectory():
    bounds = segments.segment_bounds()
    assert bounds[0][0] == 0.0 and bounds[-1][1] == pytest.approx(8.0)
    assert all(np.isclose(a[1], b[0]) for a, b in zip(bounds, bounds[1:]))
    assert [b[0] for b in bounds[1:]] == pytest.approx([2.0, 4.0, 6.0])


def test_segmentation_figure_marks_boundaries_and_every_segment_mean(data):
    trajs = data[0][:2]
    fig = segments.segmentation_figure(trajs, labels=["a", "b"])
    axes = fig.axes
    assert len(axes) == 3
    for ax in axes[:2]:
        assert all(len(lines_at_x(ax, t)) == 1 for t in (2.0, 4.0, 6.0))
        bars = [c for c in ax.collections if isinstance(c, LineCollection)]
        assert len(bars) == 2 * 4  # one horizontal mean bar per trajectory and segment
    feats = features.segment_features(trajs, False)
    dots = [ln for ln in axes[2].get_lines() if ln.get_marker() == "o"]
    assert len(dots) == 2 * 4
    got = np.array([[ln.get_xdata()[0], ln.get_ydata()[0]] for ln in dots])
    np.testing.assert_allclose(np.sort(got, axis=0), np.sort(feats.reshape(-1, 2), axis=0))
    close_all()


def test_return_vs_features_figure_has_one_panel_per_feature(data):
    demos, ratings, _ = data
    fig = segments.return_vs_features_figure(demos, ratings)
    assert len(fig.axes) == 2 * 4
    corr = model_inputs.correlations(demos, ratings)
    names = features.feature_names(False)
    for ax, name in zip(fig.axes, names):
        assert len(ax.collections) == 1 and len(ax.collections[0].get_offsets()) == len(demos)
        assert f"{corr[name]:+.2f}" in ax.get_title()
    assert len(segments.return_vs_features_figure(demos, ratings, variance=True).axes) == 4 * 4
    close_all()


def test_linear_r2_is_one_for_a_linear_return_and_less_for_the_viapoint_bowl(data):
    demos, _, _ = data
    X = features.single_gp_inputs(features.segment_features(demos, False))
    assert model_inputs.linear_r2(demos, X @ np.arange(1.0, 9.0) + 0.3) == pytest.approx(1.0, abs=1e-10)
    assert model_inputs.linear_r2(demos, true_r(demos)) < 1.0


@pytest.mark.parametrize(
    "kind, variance, n_gps, dim",
    [("single", False, 1, 8), ("single", True, 1, 16), ("multi", False, 4, 2), ("multi", True, 4, 4)],
)
def test_model_layout_reads_the_model(kind, variance, n_gps, dim):
    layout = model_inputs.model_layout(empty_model(kind, variance))
    assert (layout["layout"], layout["n_gps"], layout["input_dim"]) == (kind, n_gps, dim)
    assert layout["n_hyperparameters"] == dim + 2


# -- GP fit and the hyperparameter search --------------------------------------------------------------------
def test_gp_fit_figure_draws_both_sets_per_posterior_and_one_bar_per_input(single, data):
    _, _, batch = data
    post = single.gp.post
    posts = {"a": post, "b": gp.posterior(post.X, post.y, post.log_params + 0.1)}
    X_test = single.inputs(batch)
    fig = gp_fit.gp_fit_figure(
        posts,
        X_test,
        true_r(batch),
        spread=model_inputs.input_spread(post.X),
        input_names=features.feature_names(False),
    )
    parity, relevance = fig.axes
    bars = [c for c in parity.containers if isinstance(c, ErrorbarContainer)]
    assert len(bars) == 2 * len(posts)
    assert sorted(len(c.lines[0].get_xdata()) for c in bars) == sorted([len(post.y), len(batch)] * 2)
    assert [len(c) for c in relevance.containers if isinstance(c, BarContainer)] == [8, 8]
    expected = np.log10(np.exp(post.log_params[:8]) / model_inputs.input_spread(post.X))
    heights = [p.get_height() for p in relevance.containers[0]]
    np.testing.assert_allclose(heights, expected)
    bound_lines = [ln for ln in relevance.get_lines() if ln.get_linestyle() == ":"]
    assert sorted(ln.get_ydata()[0] for ln in bound_lines) == pytest.approx(
        np.log10(gp_search.LENGTH_SCALE_RANGE)
    )
    close_all()


def test_compare_searches_fits_every_combination_from_the_same_starts(data):
    demos, ratings, _ = data
    F = features.segment_features(demos, False)
    datasets = {"seg": (F[:, VIA_SEG], ratings), "zeros": (F[:, 0], np.zeros(len(ratings)))}
    rows, fits = search_comparison.compare_searches(datasets, restarts=(0, 2), max_iter=100, seed=3)
    assert len(rows) == len(fits) == 2 * 2 * 2
    for name in datasets:
        lmls = [fits[(name, m, 0)].lml for m in gp_search.METHODS]
        assert abs(lmls[0] - lmls[1]) < 1e-3  # a 2-D problem: both searches reach the same optimum
        for m in gp_search.METHODS:
            assert (
                fits[(name, m, 2)].lml >= fits[(name, m, 0)].lml - 1e-9
            )  # the first start is among the three
    for row in rows:
        assert (
            row["hit_cap"] is None
            if (row["method"] == "lbfgsb" or row["starts"] > 1)
            else isinstance(row["hit_cap"], bool)
        )
        assert row["method"] != "lbfgsb" or row["n_qp_solves"] == 0  # the trust region may need no QP at all


def test_bound_sides_and_hyperparameter_rows_agree_with_the_fit(data):
    demos, ratings, _ = data
    X = features.segment_features(demos, False)[:, 0]
    y = np.zeros(len(ratings))
    _, fits = search_comparison.compare_searches({"zeros": (X, y)}, methods=("lbfgsb",), max_iter=100)
    fit = fits[("zeros", "lbfgsb", 0)]
    sides = search_comparison.bound_sides(X, y, fit)
    assert sorted(sides["lower"] + sides["upper"]) == sorted(fit.at_bounds)
    rows = search_comparison.hyperparameter_rows(X, y, {"fit": fit})
    assert [r["hyperparameter"] for r in rows] == list(gp.hyperparameter_names(2))
    for r, name in zip(rows, gp.hyperparameter_names(2)):
        assert r["lower bound"] <= r["fit"] * (1 + 1e-12) and r["fit"] <= r["upper bound"] * (1 + 1e-12)
        assert r["fit on bound"] == (name in fit.at_bounds)


# -- EPD -----------------------------------------------------------------------------------------------------
def test_epd_breakdown_is_made_of_the_library_quantities(single, multi, data):
    _, _, batch = data
    for model, S in ((single, 1), (multi[0], 4)):
        br = walkthrough.epd_breakdown(model, batch, H)
        np.testing.assert_allclose(br.epd, epd.expected_policy_divergence(model, batch, batch, H))
        np.testing.assert_allclose(br.current, pibb.weights(model.returns(batch), H))
        assert br.sigma_weights.shape == (len(batch), S, 2, len(batch))
        np.testing.assert_allclose(br.sigma_weights.sum(axis=-1), 1.0)
        kl = np.sum(br.sigma_weights * np.log(br.sigma_weights / br.current), axis=-1).mean(axis=-1)
        np.testing.assert_allclose(kl, br.epd, rtol=1e-9, atol=1e-15)
        j, s = br.nominee()
        assert br.epd[j, s] == br.epd.max()
        np.testing.assert_allclose(br.seg_mean.sum(axis=1), br.mean)


def synthetic_walkthrough(model, batch, tol):
    """An EPDWalkthrough of one pass over ``batch`` (no learner; the figure only reads the fields)."""
    br = walkthrough.epd_breakdown(model, batch, H)
    j, s = br.nominee()
    asked = walkthrough.EPDRound(br, j, None, "asked", -0.01)
    stop = walkthrough.EPDRound(br, None, None, "below threshold", None)
    K = len(batch)
    return walkthrough.EPDWalkthrough(
        2,
        tuple(range(100, 100 + K)),
        tuple(k >= K // 2 for k in range(K)),
        batch,
        true_r(batch),
        (asked, stop),
        tol,
        H,
    )


def test_epd_figure_shows_the_batch_weights_and_the_threshold(single, data):
    _, _, batch = data
    walk = synthetic_walkthrough(single, batch, tol=1e-3)
    j, _ = walk.rounds[0].breakdown.nominee()
    fig = acquisition.epd_figure(walk)
    paths, returns, weights, divergence = fig.axes
    assert len(paths.get_lines()) == len(batch) + 1  # the batch and the viapoint
    assert max(paths.get_lines()[: len(batch)], key=lambda ln: ln.get_linewidth()) is paths.get_lines()[j]
    assert [len(c) for c in returns.containers if isinstance(c, ErrorbarContainer)] != []
    assert [len(c) for c in weights.containers if isinstance(c, BarContainer)] == [len(batch)] * 3
    np.testing.assert_allclose(
        [p.get_height() for p in weights.containers[0]], walk.rounds[0].breakdown.current
    )
    assert len(divergence.containers[0]) == len(batch)
    assert any(np.allclose(ln.get_ydata(), walk.tol) for ln in divergence.get_lines())
    asked = [ln for ln in divergence.get_lines() if ln.get_marker() == "v"]
    assert len(asked) == 1 and asked[0].get_xdata()[0] == j
    close_all()


def test_segment_epd_figure_needs_segments_and_marks_the_arg_max(single, multi, data):
    _, _, batch = data
    with pytest.raises(ValueError, match="multi-GP"):
        acquisition.segment_epd_figure(synthetic_walkthrough(single, batch, 1e-3))
    walk = synthetic_walkthrough(multi[0], batch, 1e-3)
    fig = acquisition.segment_epd_figure(walk)
    ax = fig.axes[0]
    assert ax.images[0].get_array().shape == (4, len(batch))
    j, s = walk.rounds[0].breakdown.nominee()
    star = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
    assert (star[0].get_xdata()[0], star[0].get_ydata()[0]) == (j, s)
    assert len(ax.patches) == int(np.sum(walk.rounds[0].breakdown.epd > walk.tol))
    close_all()


def small_learner_config(reward, tol, n_updates=3):
    return LearnerConfig(
        task=tasks.TaskConfig(task="viapoint"),
        reward=reward,
        tol=tol,
        n_initial=3,
        pibb=pibb.PIBBConfig(n_updates=n_updates),
        gp_method="lbfgsb",
        seed=11,
    )


@pytest.mark.parametrize("reward", ["single", "multi"])
def test_epd_walkthrough_follows_the_learner(reward):
    cfg = small_learner_config(reward, tol=1e-4)
    expert = ComputerExpert(cfg.task, ExpertConfig(sigma=0.004))
    walk = walkthrough.epd_walkthrough(cfg, expert)
    trial = run_trial(cfg, expert)
    learner_asked = [(q.rollout, q.segment) for q in trial.queries if q.iteration == walk.update + 1]
    ours = [(walk.rollout_ids[r.asked], r.segment) for r in walk.rounds if r.asked is not None]
    assert ours == learner_asked and ours
    assert walk.rounds[-1].asked is None and walk.rounds[-1].reason in ("below threshold", "already rated")
    n_batch = cfg.pibb.n_first if walk.update == 0 else cfg.pibb.n_new + cfg.pibb.n_reuse
    assert len(walk.rollout_ids) == len(walk.batch) == n_batch
    np.testing.assert_allclose(walk.true_returns, true_r(walk.batch))
    record = trial.updates[walk.update]  # the walkthrough shows the learner's own record of that update
    assert (walk.rollout_ids, walk.reused) == (record.batch, record.reused)
    assert [r.reason for r in walk.rounds] == [p.decision for p in record.passes]
    for r, p in zip(walk.rounds, record.passes):
        np.testing.assert_allclose(r.breakdown.epd, p.values, rtol=1e-9, atol=1e-15)


def test_epd_walkthrough_refuses_a_run_without_active_queries():
    cfg = small_learner_config("single", tol=1e9, n_updates=1)
    with pytest.raises(RuntimeError, match="no active query"):
        walkthrough.epd_walkthrough(cfg, ComputerExpert(cfg.task, ExpertConfig(sigma=0.004)))


def test_exploration_rollouts_are_the_learners_initial_demonstrations():
    cfg = small_learner_config("single", tol=0.1)
    learner, demos = Learner(cfg), []
    while (q := learner.ask()) is not None and q.iteration == 0:
        demos.append(q.traj)
        learner.tell(0.01 * len(demos))
    np.testing.assert_array_equal(
        demonstrations.exploration_rollouts(cfg, cfg.n_initial + 2)[: cfg.n_initial], np.stack(demos)
    )
    expert = ComputerExpert(cfg.task, ExpertConfig(sigma=0.0))
    np.testing.assert_allclose(
        demonstrations.rate(expert, np.stack(demos), rng=seeding.stream(0, "expert")), true_r(np.stack(demos))
    )


# -- convergence, surfaces, trajectories ---------------------------------------------------------------------
def fake_history(n, segmented):
    """Validation records with made-up scores (the trajectory is not drawn by the convergence figure)."""
    rng = np.random.default_rng(1)
    out = []
    for k in range(n):
        seg = rng.normal(0, 0.01, 4)
        extra = dict(model_segment_returns=seg, model_segment_std=np.full(4, 0.001)) if segmented else {}
        out.append(
            Validation(
                iteration=k,
                theta=np.zeros((2, 20)),
                traj=np.zeros((800, 2)),
                true_return=float(seg.sum() - 0.001),
                true_segment_returns=seg - 0.001,
                viapoint_distance=0.1,
                viaplane_sse=0.1,
                n_queries=0,
                n_rollouts=0,
                model_return=float(seg.sum()),
                model_std=0.002,
                **extra,
            )
        )
    return out


def test_convergence_figure_single_panel_with_band_and_query_ticks():
    history = fake_history(6, segmented=False)
    queries = [rated(i, i, None, it) for i, it in enumerate((0, 0, 0, 2, 4))]
    fig = convergence.convergence_figure(history, queries=queries)
    (ax,) = fig.axes
    assert len([c for c in ax.collections if isinstance(c, PolyCollection)]) == 1
    model, true, ticks = ax.get_lines()
    np.testing.assert_allclose(model.get_ydata(), [h.model_return for h in history])
    np.testing.assert_allclose(true.get_ydata(), [h.true_return for h in history])
    np.testing.assert_allclose(ticks.get_xdata(), [2, 4])  # active queries only, at their iteration
    close_all()


def test_convergence_figure_segmented_has_a_panel_per_segment():
    history = fake_history(5, segmented=True)
    queries = [rated(0, 0, VIA_SEG, 3)]
    fig = convergence.convergence_figure(history, queries=queries, segmented=True)
    assert len(fig.axes) == 4
    for s, ax in enumerate(fig.axes):
        np.testing.assert_allclose(
            ax.get_lines()[0].get_ydata(), [h.model_segment_returns[s] for h in history]
        )
        assert len(ax.get_lines()) == (3 if s == VIA_SEG else 2)
    close_all()


@pytest.mark.parametrize("segmented", [False, True])
def test_convergence_figure_draws_a_given_reference_and_the_ratings(segmented):
    """The human-expert variant: another reference under its own label, and every rating at its iteration."""
    history = fake_history(5, segmented)
    ref = np.arange(5 * (4 if segmented else 1), dtype=float).reshape((5, 4) if segmented else (5,))
    queries = [
        rated(i, i, VIA_SEG if segmented else None, it, rating=0.1 * i) for i, it in enumerate((0, 0, 2, 3))
    ]
    fig = convergence.convergence_figure(
        history,
        queries=queries,
        segmented=segmented,
        reference=ref,
        reference_label="expert return",
        show_ratings=True,
        ratings_label="ratings",
    )
    ax = fig.axes[VIA_SEG if segmented else 0]
    line = next(l for l in ax.get_lines() if l.get_label() == "expert return")
    np.testing.assert_array_equal(line.get_ydata(), ref[:, VIA_SEG] if segmented else ref)
    (scatter,) = [c for c in ax.collections if c.get_label() == "ratings"]
    np.testing.assert_allclose(scatter.get_offsets(), [[0, 0.0], [0, 0.1], [2, 0.2], [3, 0.3]])
    assert all("true return" not in l.get_label() for a in fig.axes for l in a.get_lines())
    fig = convergence.convergence_figure(history, queries=queries, segmented=segmented, reference=None)
    assert all(len(a.get_lines()) <= 2 for a in fig.axes)  # model mean and query ticks only
    with pytest.raises(ValueError, match="shape"):
        convergence.convergence_figure(history, segmented=segmented, reference=np.zeros(3))
    close_all()


def test_surface_grid_spans_the_points_plus_their_range():
    X = np.array([[0.1, 0.5], [0.3, 0.6], [0.2, 0.9]])
    gx, gy = convergence.surface_grid(X, steps=100)
    assert len(gx) == len(gy) == 301
    assert (gx[0], gx[-1]) == pytest.approx((0.1 - 0.2, 0.3 + 0.2))
    assert np.diff(gy) == pytest.approx(np.full(300, 0.4 / 100))


def test_reward_surfaces_mark_the_rated_rollouts_and_the_viapoint(multi):
    model, queries = multi
    fig = convergence.reward_surfaces_figure(model, queries=queries, steps=10)
    panels = [ax for ax in fig.axes if ax.get_title().startswith("segment")]
    assert len(panels) == 4 and len(fig.axes) == 8  # four colour bars
    for s, (ax, g) in enumerate(zip(panels, model.gps)):
        assert len(ax.images) == 1  # the GP mean
        rated = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
        assert sum(len(ln.get_xdata()) for ln in rated) == len(g.X)
        filled = [ln for ln in rated if ln.get_markerfacecolor() != "none"]
        assert sum(len(ln.get_xdata()) for ln in filled) == (4 if s == VIA_SEG else 0)
        via = [ln for ln in ax.get_lines() if ln.get_marker() == "+"]
        assert len(via) == (1 if s == VIA_SEG else 0)
    with pytest.raises(ValueError, match="MultiGPModel"):
        convergence.reward_surfaces_figure(SingleGPModel.empty(False))
    close_all()


def test_reward_surface_is_the_segment_gp_mean(multi):
    model, _ = multi
    fig = convergence.reward_surfaces_figure(model, steps=5)
    g = model.gps[VIA_SEG]
    panel = next(ax for ax in fig.axes if ax.get_title().startswith(f"segment {VIA_SEG + 1}:"))
    image = panel.images[0]
    gx, gy = convergence.surface_grid(g.X, 5)
    XX, YY = np.meshgrid(gx, gy)
    expected = gp.predict(g.post, np.column_stack([XX.ravel(), YY.ravel()]), noise=False)[0]
    np.testing.assert_allclose(
        np.asarray(image.get_array()).ravel(), expected
    )  # row i = gy[i] (origin lower)
    left, right, bottom, top = image.get_extent()
    assert left < gx[0] < gx[-1] < right and bottom < gy[0] < gy[-1] < top
    close_all()


def test_trajectories_figure_draws_each_run_in_three_panels(data):
    demos = data[0]
    fig = trajectories.trajectories_figure({"a": demos[0], "b": demos[1]})
    assert len(fig.axes) == 3
    for ax in fig.axes:
        labelled = [ln for ln in ax.get_lines() if ln.get_label() in ("a", "b")]
        assert len(labelled) == 2
    np.testing.assert_allclose(fig.axes[2].get_lines()[0].get_xydata(), demos[0])
    close_all()
