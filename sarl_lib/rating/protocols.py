"""The six human-expert protocols of the thesis (the original's manual variants) and their learner configs."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class ManualProtocol:
    """One of the six human-expert protocols of the thesis (facts §0, "manual variants").

    Attributes
    ----------
    name : key in :data:`MANUAL_PROTOCOLS`.
    original : the original MATLAB protocol file it mirrors.
    task : "viapoint" (thesis 6-3) or "viapoint_viaplane" (6-4, 6-5).
    reward : "single" (whole trajectories are rated) or "multi" (single segments are rated).
    variance_features : segment variances as extra features (thesis 6-5).
    tol : the EPD threshold lambda_a of the manual variant (raised for human rating noise, thesis 6-3-2).
    title : a one-line description for menus.
    """

    name: str
    original: str
    task: Literal["viapoint", "viapoint_viaplane"]
    reward: Literal["single", "multi"]
    variance_features: bool
    tol: float
    title: str


MANUAL_PROTOCOLS: dict[str, ManualProtocol] = {p.name: p for p in (
    ManualProtocol("viapoint_single", "viapoint_single_manual.m", "viapoint", "single", False, 1e-1,
                   "viapoint, single GP (rate whole trajectories) - thesis 6-3-2"),
    ManualProtocol("viapoint_multi", "viapoint_multi_manual.m", "viapoint", "multi", False, 1e-1,
                   "viapoint, multi GP (rate segments) - thesis 6-3-2"),
    ManualProtocol("advancedx_single", "viapoint_advancedx_single_manual.m", "viapoint_viaplane", "single",
                   False, 1e-1, "viapoint + viaplane, single GP (rate whole trajectories) - thesis 6-4-2"),
    ManualProtocol("advancedx_multi", "viapoint_advancedx_multi_manual.m", "viapoint_viaplane", "multi",
                   False, 3e-2, "viapoint + viaplane, multi GP (rate segments) - thesis 6-4-2"),
    ManualProtocol("advancedx_var_single", "viapoint_advancedx_var_single_manual.m", "viapoint_viaplane",
                   "single", True, 1e-1,
                   "viapoint + viaplane, variance features, single GP (rate whole trajectories) - thesis 6-5-2"),
    ManualProtocol("advancedx_var_multi", "viapoint_advancedx_var_multi_manual.m", "viapoint_viaplane",
                   "multi", True, 5e-2,
                   "viapoint + viaplane, variance features, multi GP (rate segments) - thesis 6-5-2"),
)}


def manual_config(protocol: str, *, seed: int = 0, n_updates: int | None = None):
    """The :class:`~sarl_lib.learner.LearnerConfig` of manual protocol ``protocol``.

    ``n_updates`` (default: PI^BB's 49) shortens a session, e.g. for a first look or a test; it is part of
    the stored config, so a short session replays as short.
    """
    from sarl_lib import learner, pibb, tasks

    if protocol not in MANUAL_PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; the manual protocols are: {', '.join(MANUAL_PROTOCOLS)}")
    p = MANUAL_PROTOCOLS[protocol]
    pibb_cfg = pibb.PIBBConfig() if n_updates is None else pibb.PIBBConfig(n_updates=int(n_updates))
    return learner.LearnerConfig(task=tasks.TaskConfig(task=p.task), reward=p.reward,
                                 variance_features=p.variance_features, tol=p.tol, pibb=pibb_cfg, seed=int(seed))

