"""One seed per trial, spawned into named, independent random streams.

A trial's integer seed goes through :class:`numpy.random.SeedSequence`; each named stream gets its own
child sequence, keyed by the stream's fixed position in :data:`STREAMS`. Drawing more numbers from one
stream (an extra expert query, say) therefore never shifts another stream (the exploration noise), and a
trial's numbers do not depend on which worker runs it or how many workers there are.
"""

from __future__ import annotations

import numpy as np

from sarl_lib import config

#: Stream names, in a fixed order: the position is the spawn key, so never reorder, only append.
STREAMS = ("exploration", "expert", "restarts", "rater", "acquisition", "interrupt", "bootstrap")


def trial_seed(master_seed: int, trial: int) -> int:
    """Integer seed of trial ``trial`` of an experiment.

    Derived from the experiment's ``master_seed`` and the trial number.
    """
    config.check_int("trial", trial, 0)
    seq = np.random.SeedSequence(entropy=int(master_seed), spawn_key=(int(trial),))
    return int(seq.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators, one per name in :data:`STREAMS`, all derived from ``seed``."""
    return {name: stream(seed, name) for name in STREAMS}


def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of stream ``name`` of a trial seeded with ``seed``."""
    if name not in STREAMS:
        raise ValueError(f"unknown random stream {name!r}; known streams: {', '.join(STREAMS)}")
    seq = np.random.SeedSequence(entropy=int(seed), spawn_key=(STREAMS.index(name),))
    return np.random.Generator(np.random.PCG64(seq))
