"""Trial runner: seeds independent of the workers, cache that recomputes nothing and survives a crash."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import assert_identical

from sarl_lib import seeding
from sarl_lib.runs import cache, measures, parallel, trials

CALLS: list[int] = []
library_hash = cache.library_hash  # the real ones (the fixture below pins them for the fake trials)
stale_sources = cache.stale_sources
FAIL_SEEDS: set[int] = set()


@dataclasses.dataclass(frozen=True, kw_only=True)
class FakeConfig:
    scale: float = 1.0
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class FakeResult:
    final_traj: np.ndarray
    viapoint_distance: float
    viaplane_sse: float
    n_queries: int
    history: tuple


def fake_trial(cfg: FakeConfig, expert) -> FakeResult:
    """Cheap stand-in for learner.run_trial: numbers decided by the seed and the config only."""
    CALLS.append(cfg.seed)
    if cfg.seed in FAIL_SEEDS:
        raise RuntimeError("simulated crash")
    rng = np.random.default_rng(cfg.seed)
    traj = cfg.scale * rng.standard_normal((800, 2))
    return FakeResult(
        traj,
        float(abs(traj[299]).sum()),
        float((traj[600:, 0] ** 2).sum()),
        int(rng.integers(10)),
        tuple({"true_return": -float(v)} for v in rng.random(4)),
    )


@pytest.fixture(autouse=True)
def _reset(monkeypatch, request):
    # The fake trial's source closure runs through trials.py into the whole learner stack, which other
    # work may edit while the suite runs; a real edit rightly changes every key (tested below on a copy),
    # so the cache-behaviour tests pin the source hash.
    if not request.node.name.startswith("test_real"):
        monkeypatch.setattr(cache, "library_hash", lambda entry, *a, **k: "pinned-for-the-test")
        monkeypatch.setattr(cache, "stale_sources", lambda names, *a, **k: [])
    CALLS.clear()
    FAIL_SEEDS.clear()
    yield
    FAIL_SEEDS.clear()


def run(tmp_path, cfg=FakeConfig(), n_trials=4, **kw):
    kw.setdefault("n_jobs", 1)
    return trials.run_trials(
        cfg,
        None,
        n_trials=n_trials,
        master_seed=7,
        cache_dir=tmp_path,
        trial_fn=fake_trial,
        progress=False,
        **kw,
    )


def test_trial_seeds_come_from_seeding(tmp_path):
    trials = run(tmp_path)
    assert trials.seeds == tuple(seeding.trial_seed(7, i) for i in range(4))
    assert [r.final_traj[0, 0] for r in trials.results] == [
        np.random.default_rng(s).standard_normal((800, 2))[0, 0] for s in trials.seeds
    ]


def test_same_numbers_with_one_and_two_workers(tmp_path):
    one = run(tmp_path / "a", n_jobs=1)
    two = run(tmp_path / "b", n_jobs=2)
    assert two.n_computed == 4
    for a, b in zip(one.results, two.results):
        np.testing.assert_array_equal(a.final_traj, b.final_traj)
    assert one.summary() == two.summary()


def test_second_run_recomputes_nothing(tmp_path):
    first = run(tmp_path)
    assert len(CALLS) == 4 and first.n_computed == 4 and first.n_cached == 0
    CALLS.clear()
    second = run(tmp_path)
    assert CALLS == [] and second.n_cached == 4 and second.n_computed == 0
    for a, b in zip(first.results, second.results):
        np.testing.assert_array_equal(a.final_traj, b.final_traj)
    # more trials later: only the new ones run
    third = run(tmp_path, n_trials=6)
    assert CALLS == list(third.seeds[4:]) and third.n_cached == 4


def test_interrupted_run_keeps_finished_trials(tmp_path):
    seeds = [seeding.trial_seed(7, i) for i in range(4)]
    FAIL_SEEDS.add(seeds[2])
    with pytest.raises(parallel.TrialError, match=r"trial 2 \(seed"):
        run(tmp_path)
    assert CALLS == seeds[:3]
    assert len(list(tmp_path.glob("*.trial"))) == 2
    assert not list(tmp_path.glob("*.tmp"))  # nothing half-written
    FAIL_SEEDS.clear()
    CALLS.clear()
    resumed = run(tmp_path)
    assert CALLS == seeds[2:] and resumed.n_cached == 2


def test_cache_key_changes_with_the_config_and_the_seed(tmp_path):
    base = run(tmp_path, n_trials=2)
    other = run(tmp_path, cfg=FakeConfig(scale=2.0), n_trials=2)
    assert set(base.keys).isdisjoint(other.keys)
    assert base.keys[0] != base.keys[1]
    assert other.n_computed == 2
    np.testing.assert_allclose(other.results[0].final_traj, 2 * base.results[0].final_traj)
    reseeded = trials.run_trials(
        FakeConfig(),
        None,
        n_trials=2,
        master_seed=8,
        cache_dir=tmp_path,
        trial_fn=fake_trial,
        progress=False,
        n_jobs=1,
    )
    assert set(reseeded.keys).isdisjoint(base.keys)


def test_cache_key_changes_with_the_sources_the_trial_runs(tmp_path):
    lib = tmp_path / "sarl_lib"
    lib.mkdir()
    (lib / "learner.py").write_text(
        "from sarl_lib import tasks\nfrom .arm import Arm\n\ndef run_trial(cfg, e):\n    from . import gp\n"
    )
    for name in ("tasks", "arm", "gp", "plotting"):
        (lib / f"{name}.py").write_text(f"NAME = {name!r}\n")
    (lib / "arm2dof.urdf").write_text("<robot/>")
    lock = tmp_path / "environment.lock"
    lock.write_text("numpy==2.0\n")
    entry = lib / "learner.py"
    assert [p.name for p in cache.source_closure(entry, lib)] == [
        "arm.py",
        "gp.py",
        "learner.py",
        "tasks.py",
    ]
    h0 = library_hash(entry, lib, lock)
    (lib / "plotting.py").write_text("colour = 'blue'\n")  # not imported by the trial: restyling is free
    assert library_hash(entry, lib, lock) == h0
    hashes = {h0}
    for path, text in (
        (lib / "gp.py", "A = 2\n"),
        (lib / "arm2dof.urdf", "<robot name='x'/>"),
        (lock, "numpy==2.1\n"),
    ):
        path.write_text(text)
        hashes.add(library_hash(entry, lib, lock))
    assert len(hashes) == 4
    inputs = cache.key_inputs(FakeConfig(), None, fake_trial, h0)
    assert cache.trial_key(inputs) != cache.trial_key({**inputs, "library": "other"})


def test_real_trial_hash_covers_the_learner_stack():
    from sarl_lib import learner

    names = {p.name for p in cache.source_closure(learner.__file__)}
    assert {"learner.py", "arm.py", "dmp.py", "pibb.py", "tasks.py", "gp.py", "seeding.py"} <= names
    assert not names & {"trajectories.py", "trials.py", "params.py", "provenance.py"}


def test_stale_sources_are_files_modified_after_the_process_started(tmp_path):
    import os
    import time

    (tmp_path / "old.py").write_text("")
    (tmp_path / "new.py").write_text("")
    now = time.time()
    os.utime(tmp_path / "old.py", (now - 100, now - 100))
    assert stale_sources(["old.py", "new.py", "gone.py"], since=now - 50, lib=tmp_path) == ["new.py"]
    assert cache.PROCESS_STARTED <= now


def test_a_trial_run_with_stale_code_is_not_cached(tmp_path, monkeypatch):
    monkeypatch.setattr(cache, "stale_sources", lambda names, *a, **k: ["arm.py"])
    with pytest.warns(RuntimeWarning, match=r"trials \[0, 1\] not cached: .*\(arm\.py\)"):
        stale = run(tmp_path, n_trials=2)
    assert stale.n_computed == 2 and not list(tmp_path.glob("*.trial"))


def test_unreadable_or_mismatched_entry_is_recomputed(tmp_path):
    first = run(tmp_path, n_trials=2)
    (tmp_path / f"{first.keys[0]}.trial").write_bytes(b"truncated")
    entry = tmp_path / f"{first.keys[1]}.trial"
    other = cache.key_inputs(FakeConfig(), None, fake_trial, "another-library")
    entry.write_bytes(cache.entry_bytes(other, first.results[1]))  # valid checksum, other inputs
    CALLS.clear()
    with pytest.warns(RuntimeWarning) as caught:
        again = run(tmp_path, n_trials=2)
    assert again.n_computed == 2 and len(CALLS) == 2
    text = " ".join(str(w.message) for w in caught)
    assert f"{first.keys[0]}.trial" in text and "bad header" in text
    assert f"{first.keys[1]}.trial" in text and "inputs do not match" in text


def test_summary_uses_n_minus_one():
    results = [FakeResult(np.zeros((800, 2)), d, 0.0, q, ()) for d, q in ((1.0, 8), (2.0, 9), (4.0, 13))]
    s = measures.summarize(results)
    assert s["viapoint_distance_mean"] == pytest.approx(7 / 3)
    assert s["viapoint_distance_std"] == pytest.approx(np.std([1.0, 2.0, 4.0], ddof=1))
    assert s["n_queries_std"] == pytest.approx(np.std([8, 9, 13], ddof=1))
    assert s["n_trials"] == 3


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(ValueError, match="n_trials"):
        run(tmp_path, n_trials=0)
    with pytest.raises(ValueError, match="n_jobs"):
        run(tmp_path, n_jobs=0)
    with pytest.raises(TypeError, match="cannot key"):
        cache.config_dict(object())


@pytest.mark.slow
def test_dask_backend_gives_the_same_numbers(tmp_path):
    from dask.distributed import LocalCluster

    local = run(tmp_path / "a", n_trials=3)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run(tmp_path / "b", n_trials=3, scheduler=cluster.scheduler_address)
    for a, b in zip(local.results, remote.results):
        np.testing.assert_array_equal(a.final_traj, b.final_traj)


@pytest.mark.slow
def test_real_pibb_baseline_same_with_one_and_two_workers(tmp_path):
    cfg = trials.baseline_config("viapoint", n_updates=3)
    kw = dict(n_trials=2, master_seed=3, progress=False)
    one = trials.run_trials(cfg, None, n_jobs=1, cache_dir=tmp_path / "a", **kw)
    two = trials.run_trials(cfg, None, n_jobs=2, cache_dir=tmp_path / "b", **kw)
    assert one.keys == two.keys
    for a, b in zip(one.results, two.results):
        np.testing.assert_array_equal(a.final_traj, b.final_traj)
        assert a.viapoint_distance == b.viapoint_distance
    assert one.curves().shape == (2, 4)


def test_run_many_gives_each_experiment_what_run_trials_gives_it(tmp_path):
    specs = [
        trials.Spec(FakeConfig(), None, 3, 7, "a"),
        trials.Spec(FakeConfig(scale=2.0), None, 2, 9, "b"),
    ]
    together = trials.run_many(
        specs, n_jobs=2, cache_dir=tmp_path / "many", trial_fn=fake_trial, progress=False
    )
    for spec, got in zip(specs, together):
        alone = trials.run_trials(
            spec.cfg,
            None,
            n_trials=spec.n_trials,
            master_seed=spec.master_seed,
            cache_dir=tmp_path / spec.name,
            trial_fn=fake_trial,
            progress=False,
            n_jobs=1,
        )
        assert got.name == spec.name and got.keys == alone.keys and got.seeds == alone.seeds
        for a, b in zip(got.results, alone.results):
            np.testing.assert_array_equal(a.final_traj, b.final_traj)
    CALLS.clear()
    again = trials.run_many(specs, n_jobs=2, cache_dir=tmp_path / "many", trial_fn=fake_trial, progress=False)
    assert CALLS == [] and [t.n_cached for t in again] == [3, 2]
    with pytest.raises(ValueError, match="n_trials"):
        trials.Spec(FakeConfig(), None, 0, 7)


def test_run_named_keys_the_chapters_variants_by_name(tmp_path):
    """run_named is run_many keyed by spec name, one pool per trial function; refuses repeated names and a
    trial function list of another length."""
    specs = [trials.Spec(FakeConfig(), None, 2, 7, "a"), trials.Spec(FakeConfig(scale=2.0), None, 1, 9, "b")]
    named = trials.run_named(
        specs, trial_fns=[fake_trial, fake_trial], n_jobs=1, cache_dir=tmp_path, progress=False
    )
    many = trials.run_many(specs, n_jobs=1, cache_dir=tmp_path, trial_fn=fake_trial, progress=False)
    assert list(named) == ["a", "b"]
    for got, want in zip(named.values(), many):
        assert got.keys == want.keys and got.seeds == want.seeds
    with pytest.raises(ValueError, match="repeated: \\['a'\\]"):
        trials.run_named([specs[0], specs[0]], trial_fns=[fake_trial] * 2, cache_dir=tmp_path)
    with pytest.raises(ValueError, match="one trial function per spec: 1 for 2 specs"):
        trials.run_named(specs, trial_fns=[fake_trial], cache_dir=tmp_path)


def test_real_trial_round_trips_through_the_cache_bit_for_bit(tmp_path):
    from sarl_lib import experts, learner, pibb, tasks

    task = tasks.TaskConfig(task="viapoint_viaplane")
    cfg = learner.LearnerConfig(task=task, reward="multi", pibb=pibb.PIBBConfig(n_updates=2), seed=5)
    expert = experts.make_expert(task, experts.ExpertConfig())
    result = learner.run_trial(cfg, expert)
    inputs = cache.key_inputs(cfg, expert, learner.run_trial, "h")
    cache.store("k" * 64, inputs, result, tmp_path)
    back = cache.load_cached("k" * 64, inputs, tmp_path)
    assert_identical(result, back)
    assert measures.trial_measures(back) == measures.trial_measures(result)


def test_codec_keeps_types_and_refuses_what_it_cannot_store():
    from sarl_lib.runs import codec

    value = {
        "t": (1, 2.5, np.float64(0.1), np.int64(3), True, None),
        3: [np.zeros((2, 3), np.float32)],
        "$": "x",
        "nan": float("nan"),
        "r": FakeResult(np.ones((800, 2)), 1.0, 2.0, 3, ({"a": 1},)),
    }
    tree, arrays = codec.encode(value)
    assert_identical(value, codec.decode(tree, arrays, modules=(FakeResult.__module__,)))
    with pytest.raises(codec.CodecError, match="not from an allowed module"):
        codec.decode(tree, arrays)
    for bad in (object(), np.array([object()]), lambda: 0):
        with pytest.raises(codec.CodecError, match="cannot store"):
            codec.encode(bad)
