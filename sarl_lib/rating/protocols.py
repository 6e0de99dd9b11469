"""The learner configs of the six human-expert protocols.

The protocols (the original's manual variants) are data: :data:`sarl_lib.thesis.MANUAL_PROTOCOLS`, read from
``params/thesis.yaml``.
"""

from __future__ import annotations

from sarl_lib import learner, pibb, tasks
from sarl_lib.thesis import MANUAL_PROTOCOLS


def manual_config(
    protocol: str,
    *,
    seed: int = 0,
    n_updates: int | None = None,
    feedback: str = "ratings",
    query_cost: tuple[float, float] | None = None,
):
    """The :class:`~sarl_lib.learner.LearnerConfig` of manual protocol ``protocol``.

    ``n_updates`` (default: PI^BB's 49) shortens a session, e.g. for a first look or a test; it is part of
    the stored config, so a short session replays as short. ``feedback`` ("ratings", the protocol's own;
    "comparisons"; "mixed") and ``query_cost`` ((rating, comparison) cost dividing EPD, or None) are
    :class:`~sarl_lib.learner.LearnerConfig`'s (chapter 9): a session with comparisons is no chapter-6
    protocol's any more, so it stays a draft (:mod:`sarl_lib.runs.session_fit`).
    """
    if protocol not in MANUAL_PROTOCOLS:
        raise ValueError(
            f"unknown protocol {protocol!r}; the manual protocols are: {', '.join(MANUAL_PROTOCOLS)}"
        )
    p = MANUAL_PROTOCOLS[protocol]
    pibb_cfg = pibb.PIBBConfig() if n_updates is None else pibb.PIBBConfig(n_updates=int(n_updates))
    return learner.LearnerConfig(
        task=tasks.TaskConfig(task=p.task),
        reward=p.reward,
        variance_features=p.variance_features,
        tol=p.tol,
        pibb=pibb_cfg,
        seed=int(seed),
        feedback=feedback,
        query_cost=None if query_cost is None or len(query_cost) == 0 else tuple(query_cost),
    )
