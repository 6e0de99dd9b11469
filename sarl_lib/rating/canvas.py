"""The rating window's query figure, kept between queries.

Thesis Figs. 6-1 (whole trajectory) and 6-2 (one segment).

One :class:`QueryFigure` per window: the figure, its axes, the references and every artist are made once;
each query only updates the artists' data (``set_data``, ``set_segments``, patch geometry) and redraws only
them (blitting): the static part of a view -- axes, ticks, labels, legend, colour bar, references -- is
rendered once per view (whole trajectory, or segment s) and its limits, which only grow when a rollout
leaves them, and every query restores it and draws its own artists on top before one PNG is encoded.

What it shows (facts §8, improved):

* three panels, tool x-t, y-t and x-y (axis equal), segment borders at 2, 4, 6 s;
* the rollout to rate as a thick orange line -- or, for a segment query, the whole rollout in black with that
  segment thick orange on a shaded time band, the x-y panel zoomed on the segment;
* the rollouts rated earlier (for a segment query: rated for that segment) on a grey scale by their rating,
  with a colour bar of the session's rating scale (darker = higher), so every grey line can be read;
* the segment means (the reward model's features) as lines in the model colour with a diamond at the
  segment centre, and in the x-y panel as diamonds; with variance features each segment's spread (mean +-
  one standard deviation: a band in the time panels, an ellipse in x-y), what the model sees besides the
  means (thesis 7-3);
* the references of :func:`sarl_lib.figures.trajectories.draw_task`: the viapoint as a black '+' in all
  three panels, the viaplane x = 0.5 m (6.01-8 s) as a line in the viaplane colour.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap, Normalize
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch, Rectangle
from PIL import Image

from sarl_lib import features, tasks
from sarl_lib.figures import style
from sarl_lib.figures.segments import segment_bounds
from sarl_lib.figures.trajectories import draw_task, time_axis
from sarl_lib.rating.plots import reference_handles, window_panels

#: Earlier ratings on a grey scale: light for the scale's low end, dark for its high end.
GREYS = ListedColormap(colormaps["Greys"](np.linspace(0.28, 0.95, 256)), name="rating-greys")
N_SEG = tasks.N_SEGMENTS
#: The colours: the rollout to rate, the segment features (the model's inputs), the references.
TO_RATE, FEATURE, BLACK = style.RATED_COLOUR, style.MODEL_COLOUR, style.VIAPOINT_COLOUR
#: Each segment's time span [t_first, t_last] (s) and its samples (an index into a trajectory).
SPANS = tuple(segment_bounds())
SLICES = tuple(slice(first - 1, last) for first, last in tasks.SEGMENTS)


def segment_stats(traj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment mean and std (N - 1) of tool (x, y).

    Both ``(4, 2)``: the model's features (:func:`sarl_lib.features.segment_features`).
    """
    feats = features.segment_features(traj, variance=True)
    return feats[:, :2], np.sqrt(feats[:, 2:])


class QueryFigure:
    """The persistent query figure of a session (see the module docstring).

    Parameters
    ----------
    task : "viapoint" or "viapoint_viaplane".
    variance : the reward model uses segment variances: draw each segment's spread.
    low, high : the rating scale (the colour bar's range).
    """

    def __init__(self, task: str, variance: bool, low: float = 0.0, high: float = 10.0) -> None:
        self.task, self.variance = task, variance
        self.norm = Normalize(low, high)
        self.fig, self.axes = window_panels((11.6, 3.0), bottom=0.28)
        FigureCanvasAgg(self.fig)
        self.fig.subplots_adjust(left=0.055, right=0.935, top=0.855, bottom=0.28, wspace=0.27)
        draw_task(self.axes, task)
        self._make_rollout_artists()
        self._make_feature_artists()
        cax = self.fig.add_axes([0.948, 0.28, 0.009, 0.575])
        bar = self.fig.colorbar(ScalarMappable(self.norm, GREYS), cax=cax)
        bar.set_label("earlier ratings", fontsize=8)
        bar.ax.tick_params(labelsize=7)
        self.title = self.fig.suptitle("", fontsize=11, x=0.01, y=0.985, ha="left")
        self.xy_title = self.axes[2].set_title("", fontsize=9, color="0.35")
        self.legends = {mode: self._legend(mode) for mode in ("whole", "segment")}
        self.axes[2].set_aspect("equal", adjustable="box")
        self.fig.set_dpi(self.fig.dpi * self.SCALE)
        self._limits: dict[object, tuple] = {}
        self._backgrounds: dict[object, object] = {}
        self._dynamic = [
            *self.bg_faint,
            *self.bg,
            *self.span,
            *self.full,
            *self.part,
            *self.p300,
            *[a for row in self.means + self.diamonds + self.bands for a in row],
            *self.xy_diamonds,
            *self.ellipses,
            *self.labels,
            *self.cross,
            self.title,
        ]
        for artist in self._dynamic:
            artist.set_animated(True)

    #: Rendering resolution relative to the layout (100 dpi): 1.25 is crisp and still cheap to encode.
    SCALE = 1.25

    # -- construction ---------------------------------------------------------------------------------------
    def _make_rollout_artists(self) -> None:
        self.bg_faint = [
            ax.add_collection(LineCollection([], colors="0.88", lw=0.7, zorder=1)) for ax in self.axes
        ]
        self.bg = [
            ax.add_collection(LineCollection([], cmap=GREYS, norm=self.norm, lw=1.0, zorder=2))
            for ax in self.axes
        ]
        self.span = []
        for ax in self.axes[:2]:
            rect = Rectangle(
                (0, 0), 0, 1, transform=ax.get_xaxis_transform(), color=TO_RATE, alpha=0.07, lw=0, zorder=0
            )
            self.span.append(ax.add_patch(rect))
        self.full = [ax.plot([], [], color=TO_RATE, lw=2.6, zorder=6)[0] for ax in self.axes]
        self.part = [
            ax.plot([], [], color=TO_RATE, lw=3.0, zorder=6, solid_capstyle="round")[0] for ax in self.axes
        ]
        self.p300 = [
            ax.plot([], [], "o", color=TO_RATE, mec=BLACK, mew=0.9, ms=6.5, zorder=10)[0] for ax in self.axes
        ]

    def _make_feature_artists(self) -> None:
        ax_xt, ax_yt, ax_xy = self.axes
        self.means, self.diamonds, self.bands = [], [], []
        for ax in (ax_xt, ax_yt):
            self.means.append([ax.plot([], [], color=FEATURE, lw=1.8, zorder=7)[0] for _ in range(N_SEG)])
            self.diamonds.append(
                [
                    ax.plot([], [], "D", color=FEATURE, mec="white", mew=0.8, ms=6.5, zorder=8)[0]
                    for _ in range(N_SEG)
                ]
            )
            self.bands.append(
                [
                    ax.add_patch(Rectangle((0, 0), 0, 0, color=FEATURE, alpha=0.16, lw=0, zorder=4))
                    for _ in range(N_SEG)
                ]
            )
        self.xy_diamonds = [
            ax_xy.plot([], [], "D", color=FEATURE, mec="white", mew=0.8, ms=6.5, zorder=8)[0]
            for _ in range(N_SEG)
        ]
        self.ellipses = [
            ax_xy.add_patch(Ellipse((0, 0), 0, 0, facecolor=FEATURE, alpha=0.16, lw=0, zorder=4))
            for _ in range(N_SEG)
        ]
        self.labels = [
            ax_xy.annotate(
                f"S{s + 1}",
                (0, 0),
                xytext=(5, -10),
                textcoords="offset points",
                fontsize=8,
                color=FEATURE,
                zorder=8,
            )
            for s in range(N_SEG)
        ]
        self.cross = (
            ax_xy.axvline(0, color=FEATURE, lw=0.9, ls="--", alpha=0.7, zorder=4),
            ax_xy.axhline(0, color=FEATURE, lw=0.9, ls="--", alpha=0.7, zorder=4),
        )

    def _legend(self, mode: str):
        if mode == "whole":
            h = [
                Line2D([], [], color=TO_RATE, lw=2.6, label="rollout to rate"),
                Line2D(
                    [],
                    [],
                    color=TO_RATE,
                    marker="o",
                    mec=BLACK,
                    ms=6,
                    ls="none",
                    label="its position at t = 3 s",
                ),
            ]
        else:
            h = [
                Line2D([], [], color=BLACK, lw=1.0, label="rollout"),
                Line2D([], [], color=TO_RATE, lw=3.0, label="segment to rate"),
            ]
        h.append(Line2D([], [], color="0.5", lw=1.0, label="rated earlier (grey scale: colour bar)"))
        h.append(Line2D([], [], color=FEATURE, lw=1.8, marker="D", ms=6, mec="white", label="segment mean"))
        if self.variance:
            h.append(Patch(color=FEATURE, alpha=0.25, label="segment mean \u00b1 std (variance features)"))
        h.extend(reference_handles(self.task))
        legend = self.fig.legend(
            handles=h,
            loc="lower center",
            bbox_to_anchor=(0.49, 0.0),
            fontsize=8,
            frameon=False,
            ncol=len(h) if len(h) <= 6 else (len(h) + 1) // 2,
            columnspacing=1.3,
        )
        legend.set_visible(False)
        return legend

    # -- one query ------------------------------------------------------------------------------------------
    def update(
        self, traj: np.ndarray, segment: int | None, background: list[tuple[np.ndarray, float]], title: str
    ) -> None:
        """Show ``traj (800, 2)`` to rate, whole or only ``segment``.

        With ``background`` -- (trajectory ``(800, 2)``, rating) of the rollouts rated earlier -- and
        ``title``.
        """
        t = time_axis(len(traj))
        sl = slice(None) if segment is None else SLICES[segment]
        whole = segment is None
        self._update_background(t, sl, background, whole)
        for i, (xs, ys) in enumerate(((t, traj[:, 0]), (t, traj[:, 1]), (traj[:, 0], traj[:, 1]))):
            self.full[i].set_data(xs, ys)
            self.full[i].set(
                color=TO_RATE if whole else BLACK, lw=2.6 if whole else 1.0, zorder=6 if whole else 5
            )
            self.part[i].set_data(xs[sl], ys[sl])
            self.part[i].set_visible(not whole)
        p = traj[tasks.VIAPOINT_SAMPLE - 1]
        t_v = tasks.VIAPOINT_SAMPLE * tasks.DT
        for artist, (x, y) in zip(self.p300, ((t_v, p[0]), (t_v, p[1]), (p[0], p[1]))):
            artist.set_data([x], [y])
            artist.set_visible(whole)
        for rect in self.span:
            if not whole:
                t0, t1 = SPANS[segment]
                rect.set_x(t0)
                rect.set_width(t1 - t0)
            rect.set_visible(not whole)
        self._update_features(traj, segment)
        self._key = "whole" if whole else segment
        self._view(self._key, self._wanted_limits(traj, segment, background))
        self.title.set_text(title)
        self.xy_title.set_text("" if whole else f"x\u2013y, segment {segment + 1} (zoomed)")
        self.legends["whole"].set_visible(whole)
        self.legends["segment"].set_visible(not whole)

    def _update_background(self, t, sl, background, whole: bool) -> None:
        ratings = np.array([r for _, r in background], float)
        for i in range(3):
            if i < 2:
                lines = [np.column_stack([t, bg[:, i]]) for bg, _ in background]
            else:
                lines = [bg for bg, _ in background]
            self.bg[i].set_segments([line[sl] for line in lines])
            self.bg[i].set_array(ratings)
            self.bg_faint[i].set_segments([] if whole else lines)

    def _update_features(self, traj: np.ndarray, segment: int | None) -> None:
        mean, std = segment_stats(traj)
        shown = range(N_SEG) if segment is None else (segment,)
        for s in range(N_SEG):
            on = s in shown
            t0, t1 = SPANS[s]
            for d in range(2):
                self.means[d][s].set_data([t0, t1], [mean[s, d]] * 2)
                self.diamonds[d][s].set_data([(t0 + t1) / 2], [mean[s, d]])
                band = self.bands[d][s]
                band.set_bounds(t0, mean[s, d] - std[s, d], t1 - t0, 2 * std[s, d])
                for artist in (self.means[d][s], self.diamonds[d][s]):
                    artist.set_visible(on)
                band.set_visible(on and self.variance)
            self.xy_diamonds[s].set_data([mean[s, 0]], [mean[s, 1]])
            self.xy_diamonds[s].set_visible(on)
            e = self.ellipses[s]
            e.set_center((mean[s, 0], mean[s, 1]))
            e.width, e.height = 2 * std[s, 0], 2 * std[s, 1]
            e.set_visible(on and self.variance)
            self.labels[s].xy = (mean[s, 0], mean[s, 1])
            self.labels[s].set_visible(segment is None)
        if segment is not None:
            self.cross[0].set_xdata([mean[segment, 0]] * 2)
            self.cross[1].set_ydata([mean[segment, 1]] * 2)
        for line in self.cross:
            line.set_visible(segment is not None)

    def _wanted_limits(self, traj: np.ndarray, segment: int | None, background) -> tuple:
        """Limits that show this query's data and references.

        (ylim x-t, ylim y-t, (xlim, ylim) x-y).
        """
        every = np.concatenate([traj[None]] + [bg[None] for bg, _ in background])  # (m, 800, 2)
        mean, std = segment_stats(traj)
        out = []
        for d in range(2):
            values = [
                every[..., d].ravel(),
                mean[:, d] - std[:, d],
                mean[:, d] + std[:, d],
                [tasks.VIAPOINT[d]],
            ]
            if d == 0 and self.task == "viapoint_viaplane":
                values.append([tasks.PLANE_X])
            lo, hi = min(np.min(v) for v in values), max(np.max(v) for v in values)
            out.append((lo, hi))
        sl = slice(None) if segment is None else SLICES[segment]
        pts = [every[:, sl].reshape(-1, 2)]
        if segment is None or segment == tasks.segment_of(tasks.VIAPOINT_SAMPLE):
            pts.append(np.array([tasks.VIAPOINT]))
        pts = np.concatenate(pts)
        out.append((tuple(pts.min(axis=0)), tuple(pts.max(axis=0))))
        return tuple(out)

    def _view(self, key, wanted: tuple) -> None:
        """Set the limits of view ``key`` so they contain ``wanted``.

        They only grow (then the view's static background is rendered again).
        """
        old = self._limits.get(key)
        if old is not None and _contains(old, wanted):
            limits = old
        else:
            limits = wanted if old is None else _union(old, wanted)
            limits = _padded(limits)
            self._limits[key] = limits
            self._backgrounds.pop(key, None)
        (y0, y1), (v0, v1), ((x0, w0), (x1, w1)) = limits
        self.axes[0].set_ylim(y0, y1)
        self.axes[1].set_ylim(v0, v1)
        centre, half = ((x0 + x1) / 2, (w0 + w1) / 2), 0.5 * max(x1 - x0, w1 - w0)
        self.axes[2].set_xlim(centre[0] - half, centre[0] + half)
        self.axes[2].set_ylim(centre[1] - half, centre[1] + half)

    def png(self) -> bytes:
        """The current query as PNG bytes.

        The static background of its view restored, its own artists drawn on top, encoded at a fast zlib
        level.
        """
        canvas = self.fig.canvas
        key = self._key
        if key not in self._backgrounds:
            canvas.draw()
            self._backgrounds[key] = canvas.copy_from_bbox(self.fig.bbox)
        canvas.restore_region(self._backgrounds[key])
        for artist in sorted(self._dynamic, key=lambda a: a.get_zorder()):
            if artist.get_visible():
                self.fig.draw_artist(artist)
        image = Image.fromarray(np.asarray(canvas.buffer_rgba())).convert("RGB")
        buf = io.BytesIO()
        image.save(buf, format="PNG", compress_level=1)
        return buf.getvalue()


def _contains(limits: tuple, wanted: tuple) -> bool:
    (a, b, (lo, hi)), (c, d, (wlo, whi)) = limits, wanted
    inside = lambda big, small: big[0] <= small[0] and small[1] <= big[1]  # noqa: E731
    return inside(a, c) and inside(b, d) and all(lo[i] <= wlo[i] and whi[i] <= hi[i] for i in range(2))


def _union(old: tuple, new: tuple) -> tuple:
    (a, b, (lo, hi)), (c, d, (nlo, nhi)) = old, new
    span = lambda p, q: (min(p[0], q[0]), max(p[1], q[1]))  # noqa: E731
    return (span(a, c), span(b, d), (tuple(np.minimum(lo, nlo)), tuple(np.maximum(hi, nhi))))


def _padded(limits: tuple) -> tuple:
    """Limits with a margin on every side.

    8 % of the range in the time panels, 10 % of the larger side in x-y.
    """
    (a, b, (lo, hi)) = limits
    pad = lambda p: (p[0] - 0.08 * max(p[1] - p[0], 1e-3), p[1] + 0.08 * max(p[1] - p[0], 1e-3))  # noqa: E731
    side = max(max(hi[0] - lo[0], hi[1] - lo[1]), 0.04)
    m = 0.1 * side
    return (pad(a), pad(b), ((lo[0] - m, lo[1] - m), (hi[0] + m, hi[1] + m)))
