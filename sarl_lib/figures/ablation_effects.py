"""Chapter 10's figure: each ablation's effect on each measure of Tables 6-2 ... 6-7, in thesis stds.

A heat map: one row per ablation, one column per (table, method, measure); the colour and the number are the
ablated mean minus chapter 6's, divided by the thesis's std of that cell (blank where the ablation did not
run). A flagged column is marked with the report's flag.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from sarl_lib.figures import style


def effects_heatmap(
    rows: Sequence[str],
    columns: Sequence[str],
    effects: np.ndarray,
    *,
    flagged: Sequence[str] = (),
    title: str = "",
    limit: float = 3.0,
):
    """The heat map of ``effects (len(rows), len(columns))`` (NaN: not run), colours clipped at ±``limit``.

    Columns named in ``flagged`` get a dagger. Returns the figure."""
    effects = np.asarray(effects, float)
    if effects.shape != (len(rows), len(columns)):
        raise ValueError(f"effects must have shape ({len(rows)}, {len(columns)}); got {effects.shape}")
    fig, ax = style.subplots(height=0.38 * len(rows) + 2.4)
    masked = np.ma.masked_invalid(effects)
    im = ax.imshow(masked, cmap="RdBu_r", vmin=-limit, vmax=limit, aspect="auto")
    for (i, j), v in np.ndenumerate(effects):
        if np.isfinite(v):
            ax.text(j, i, f"{v:+.1f}", ha="center", va="center", fontsize=7)
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    labels = [f"{c} †" if c in flagged else c for c in columns]
    ax.set_xticks(range(len(columns)), labels, rotation=60, ha="right", fontsize=7)
    fig.colorbar(im, ax=ax, label="(ablated - chapter 6) / thesis std")
    if title:
        ax.set_title(title, fontsize=9)
    return fig
