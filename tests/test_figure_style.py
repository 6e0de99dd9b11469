"""One figure style: each method and task element has its colour in every figure (read off the returned
figures' artists), flat segments get no band, log axes label their decades only."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.colors import to_hex

from sarl_lib import tasks
from sarl_lib.figures import convergence, curves, style, trajectories
from sarl_lib.rating.canvas import QueryFigure
from sarl_lib.rating.plots import final_figure
from sarl_lib.records import RatedQuery, Validation

M = style.METHOD_COLOURS
VIA_SEG = tasks.segment_of(tasks.VIAPOINT_SAMPLE)


def trajs(n, shift=0.0):
    t = np.linspace(0.0, 1.0, tasks.N_SAMPLES)
    base = np.stack([0.5 * t + shift, 0.5 - 0.2 * t], axis=1)
    return base[None] + np.random.default_rng(0).normal(0, 0.01, (n, 1, 2))


def colours_of(ax):
    """``{label: hex colour}`` of the labelled lines of ``ax``."""
    return {l.get_label(): to_hex(l.get_color()) for l in ax.get_lines() if not l.get_label().startswith("_")}


def teardown_function():
    plt.close("all")


def test_the_methods_have_distinct_fixed_colours_and_labels_name_them():
    assert len(set(M.values())) == 4 and set(M) == {"pibb", "single", "multi", "thesis"}
    assert [
        style.method_of(x)
        for x in (
            "PI^BB RL (20 trials)",
            "SARL single GP (3 trials)",
            "SARL multi GP, SIMULATED rater",
            "thesis (final)",
            "trajectory",
        )
    ] == ["pibb", "single", "multi", "thesis", None]
    assert not {style.VIAPOINT_COLOUR, style.VIAPLANE_COLOUR, style.RATED_COLOUR} & set(M.values())


def test_trajectory_summary_and_single_runs_draw_each_method_in_its_colour():
    groups = {
        "SARL multi GP (2 trials)": trajs(2),
        "PI^BB RL (2 trials)": trajs(2, 0.05),
        "SARL single GP (2 trials)": trajs(2, 0.1),
    }
    fig = trajectories.trajectory_summary(groups, "viapoint_viaplane")
    for ax in fig.axes:
        lines = colours_of(ax)
        assert lines["average SARL multi GP (2 trials)"] == M["multi"].lower()
        assert lines["average PI^BB RL (2 trials)"] == M["pibb"].lower()
        assert lines["average SARL single GP (2 trials)"] == M["single"].lower()
    assert colours_of(fig.axes[0])["reference viapoint"] == style.VIAPOINT_COLOUR.lower()
    assert colours_of(fig.axes[0])["reference viaplane"] == style.VIAPLANE_COLOUR.lower()
    fig = trajectories.trajectories_figure({"single GP": trajs(1)[0], "multi GP": trajs(1, 0.1)[0]})
    assert {"single GP": M["single"].lower(), "multi GP": M["multi"].lower()}.items() <= colours_of(
        fig.axes[0]
    ).items()


def test_learning_curves_colour_by_method_with_the_thesis_reference_and_log_tick_labels():
    panels = {
        "viapoint distance [m]": {
            "SARL single GP": np.abs(np.random.default_rng(1).normal(0.1, 0.02, (3, 6))),
            "PI^BB RL": np.full((1, 6), 0.05),
        }
    }
    fig = curves.learning_curves(panels, reference={"viapoint distance [m]": 0.02})
    (ax,) = fig.axes
    lines = colours_of(ax)
    assert lines["average SARL single GP (3 trials)"] == M["single"].lower()
    assert lines["average PI^BB RL (1 trials)"] == M["pibb"].lower()
    assert lines["thesis (final)"] == M["thesis"].lower()
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert [c.get_label() for c in bands] == ["std SARL single GP"]  # one trial: no band
    assert tick_labels(ax)  # the curves span less than a decade: labelled all the same
    assert ax.get_legend() is None and fig.legends  # the legend sits outside the panels


@pytest.mark.parametrize("band, scale", [("std", 1.0), ("se", 1.0 / np.sqrt(4))])
def test_learning_curves_draw_a_std_or_standard_error_band_clipped_on_a_log_axis(band, scale):
    values = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]]) * 1e-2
    fig = curves.learning_curves({"distance": {"SARL single GP": values}}, band=band)
    (poly,) = [c for c in fig.axes[0].collections if isinstance(c, PolyCollection)]
    assert poly.get_label() == f"{curves.BAND_NAMES[band]} SARL single GP"
    half = values.std(axis=0, ddof=1) * scale
    top = poly.get_paths()[0].vertices[:, 1].max()
    assert top == pytest.approx((values.mean(axis=0) + half).max())
    low = poly.get_paths()[0].vertices[:, 1].min()
    assert low == pytest.approx(max((values.mean(axis=0) - half).min(), values.min()))
    with pytest.raises(ValueError, match="band"):
        curves.learning_curves({"distance": {"x": values}}, band="sem")


def test_save_writes_png_and_pdf_atomically(tmp_path):
    fig = trajectories.task_figure("viapoint")
    written = trajectories.save(fig, "task", folder=tmp_path)
    assert [p.name for p in written] == ["task.png", "task.pdf"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["task.pdf", "task.png"]  # no temporary file left
    assert written[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and written[1].read_bytes()[:4] == b"%PDF"


def history(n):
    seg = np.array([0.0, -0.02, 0.0, 0.0])
    return [
        Validation(
            iteration=k,
            theta=np.zeros((2, 20)),
            traj=np.zeros((800, 2)),
            true_return=-0.02,
            true_segment_returns=seg,
            viapoint_distance=0.1,
            viaplane_sse=0.1,
            n_queries=0,
            n_rollouts=0,
            model_return=-0.02 + 0.001 * k,
            model_std=0.003,
            model_segment_returns=seg + 0.001 * k,
            model_segment_std=np.array([1e-6, 0.003, 1e-6, 1e-6]),
        )
        for k in range(n)
    ]


@pytest.mark.parametrize("segmented", [False, True])
def test_convergence_model_line_has_the_colour_of_its_layout(segmented):
    fig = convergence.convergence_figure(history(4), segmented=segmented)
    for ax in fig.axes:
        lines = colours_of(ax)
        assert lines["reward model return"] == M["multi" if segmented else "single"].lower()
        assert lines["true return"] == style.REFERENCE_COLOUR.lower()


def test_a_segment_whose_ratings_are_all_equal_gets_no_band_and_a_readable_axis():
    queries = [
        RatedQuery(i, i, s, 0, -0.02 - 0.01 * i if s == VIA_SEG else 0.0, None, "initial")
        for i in range(3)
        for s in range(4)
    ]
    fig = convergence.convergence_figure(history(4), queries=queries, segmented=True)
    for s, ax in enumerate(fig.axes[:4]):
        bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
        assert len(bands) == (1 if s == VIA_SEG else 0)
        if s != VIA_SEG:
            low, high = ax.get_ylim()
            assert high - low > 1e-3  # not the ~1e-6 range of the flat GP's std


def test_variants_take_their_method_colour_first_then_the_variant_colours():
    rng = np.random.default_rng(3)
    panel_curves = {
        "viapoint_computer multi: viapoint distance [m]": {
            "EPD (thesis)": rng.uniform(0.01, 0.1, (3, 5)),
            "random": rng.uniform(0.01, 0.1, (3, 5)),
        },
        "viapoint_computer single: viapoint distance [m]": {"EPD (thesis)": rng.uniform(0.01, 0.1, (3, 5))},
    }
    fig = curves.learning_curves(panel_curves, band="se", colour_by="variant")
    multi, single = fig.axes[:2]
    assert colours_of(multi) == {
        "EPD (thesis) (3)": M["multi"].lower(),
        "random (3)": style.VARIANT_COLOURS[0].lower(),
    }
    assert colours_of(single) == {"EPD (thesis) (3)": M["single"].lower()}
    legend = multi.get_legend()  # variants: one compact legend per panel, the means only
    assert [t.get_text() for t in legend.get_texts()] == ["EPD (thesis) (3)", "random (3)"]
    assert fig.get_size_inches()[0] == style.WIDTH and tick_labels(multi)
    # one panel per row beside its legend: the data keep more than half the figure's width
    assert multi.get_position().width > 0.5 and multi.get_position().x1 < legend.get_window_extent().x0 / (
        fig.dpi * style.WIDTH
    )
    assert not set(style.VARIANT_COLOURS) & set(M.values())


def test_the_rating_window_draws_in_the_report_colours():
    traj = trajs(1)[0]
    q = QueryFigure("viapoint_viaplane", variance=True)
    q.update(traj, None, [(trajs(1, 0.05)[0], 4.0)], "query 1")
    lines = [l for ax in q.axes for l in ax.get_lines() if l.get_visible() and len(l.get_xdata())]
    colours = {to_hex(l.get_color()) for l in lines}
    assert style.RATED_COLOUR.lower() in colours and style.MODEL_COLOUR.lower() in colours
    planes = [l for l in q.axes[2].get_lines() if to_hex(l.get_color()) == style.VIAPLANE_COLOUR.lower()]
    assert planes, "the viaplane is drawn in its colour"
    fig = final_figure(traj, task="viapoint_viaplane", title="final")
    assert {to_hex(l.get_color()) for ax in fig.axes for l in ax.get_lines()} >= {
        style.MODEL_COLOUR.lower(),
        style.VIAPOINT_COLOUR.lower(),
    }


def tick_labels(ax, axis: str = "y") -> list[str]:
    """The non-empty tick labels (major and minor) ``ax`` draws on ``axis``."""
    ax.figure.canvas.draw()
    which = ax.yaxis if axis == "y" else ax.xaxis
    return [t.get_text() for t in which.get_ticklabels() + which.get_ticklabels(minor=True) if t.get_text()]


def test_a_log_axis_has_tick_labels_within_a_decade_and_decades_only_across_many():
    fig, (narrow, wide) = style.subplots(1, 2)
    narrow.plot([0, 1], [0.031, 0.072])  # no decade inside: matplotlib's plain log axis labels none
    wide.plot([0, 1], [1e-4, 10.0])
    for ax in (narrow, wide):
        style.log_axis(ax)
    assert len(tick_labels(narrow)) >= 2
    assert set(tick_labels(wide)) <= {f"$\\mathdefault{{10^{{{k}}}}}$" for k in range(-5, 3)}


def test_pibb_is_typeset_in_every_saved_text():
    fig, ax = style.subplots()
    ax.plot([0, 1], [0, 1], label="PI^BB RL (20 trials)")
    ax.plot([0, 1], [1, 0], label="$x$ PI^BB $y$")
    ax.set_title("SARL against PI^BB")
    ax.legend()
    trajectories.figure_bytes(fig)
    assert ax.get_title() == "SARL against PI$^{BB}$"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "PI$^{BB}$ RL (20 trials)",
        "$x$ PI$^{BB}$ $y$",
    ]
    trajectories.close(fig)
