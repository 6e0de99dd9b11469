"""Real learner trials on a local dask cluster (two worker processes, one thread each) give exactly the
numbers of joblib's local workers, and go through the same per-trial cache."""

from __future__ import annotations

import numpy as np
import pytest

from sarl_lib import pibb, tasks
from sarl_lib.experts import ExpertConfig, make_expert
from sarl_lib.learner import LearnerConfig
from sarl_lib.report import records, tables
from sarl_lib.runs import cache, trials

pytestmark = pytest.mark.slow


def specs():
    task = tasks.TaskConfig(task="viapoint_viaplane")
    out = [
        trials.Spec(
            LearnerConfig(task=task, reward=kind, tol=0.01, n_initial=4, pibb=pibb.PIBBConfig(n_updates=2)),
            make_expert(task, ExpertConfig(sigma=0.004)),
            2,
            5,
            f"dask {kind}",
        )
        for kind in ("single", "multi")
    ]
    out.append(
        trials.Spec(
            trials.baseline_config("viapoint_viaplane", n_updates=2, w_plane=3.0),
            None,
            2,
            5,
            "dask pibb",
        )
    )
    return out


def assert_same(a, b):
    assert a.keys == b.keys and a.seeds == b.seeds
    for x, y in zip(a.results, b.results):
        np.testing.assert_array_equal(x.final_traj, y.final_traj)
        assert (x.n_queries, x.queries, x.n_rollouts) == (y.n_queries, y.queries, y.n_rollouts)
        assert [h.true_return for h in x.history] == [h.true_return for h in y.history]
        assert [h.model_return for h in x.history] == [h.model_return for h in y.history]


def test_dask_cluster_gives_the_numbers_of_joblib_and_uses_the_cache(tmp_path):
    from dask.distributed import LocalCluster

    local = trials.run_many(specs(), n_jobs=2, cache_dir=tmp_path / "joblib", progress=False)
    serial = trials.run_many(specs(), n_jobs=1, cache=False, progress=False)
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        remote = trials.run_many(
            specs(), scheduler=cluster.scheduler_address, cache_dir=tmp_path / "dask", progress=False
        )
        again = trials.run_many(
            specs(), scheduler=cluster.scheduler_address, cache_dir=tmp_path / "dask", progress=False
        )
    for a, b, c, d in zip(local, serial, remote, again):
        assert_same(a, b)
        assert_same(a, c)
        assert_same(a, d)
    assert [t.n_computed for t in remote] == [2, 2, 2] and [t.n_cached for t in again] == [2, 2, 2]
    assert len(list((tmp_path / "dask").glob("*.trial"))) == 6
    # and the tables made from them are byte-identical
    texts = []
    for name, done in (("joblib", local), ("dask", remote)):
        methods = {
            k: records.method_record(
                t.results,
                source="true" if k == "pibb" else "computer",
                config=s.cfg.to_dict(),
                expert=cache.config_dict(s.expert),
            )
            for k, s, t in zip(("single", "multi", "pibb"), specs(), done)
        }
        record = records.experiment_record("viaplane_computer", {"profile": "test", "n_updates": 2}, methods)
        folder = tmp_path / f"tables-{name}"
        records.save_record(record, folder)
        tables.save_results_table(record, folder)
        texts.append({p.name: p.read_bytes() for p in sorted(folder.iterdir())})
    assert texts[0] == texts[1]
