"""The trials x updates estimate before a run: printed past an hour, confirmed past a day (issue 22)."""

from __future__ import annotations

import json
import os
import shutil

import pytest

from sarl_lib import paths
from sarl_lib.runs import chapter10, estimate, params

#: The runs under params/ (each resolve-all writes one file per run).
N_RUNS = len(params.runs())
#: A cold thesis-scale run as recorded in report/logs/reproduce.jsonl (the slowest of docs/performance.md's).
FULL_RUN = {
    "profile": "full",
    "started_at": "2026-12-20T10:00:00+00:00",
    "wall_time_s": 1158.0,
    "cpu_count": 2,
    "notebooks": 13,
    "notebooks_rebuilt": [f"nb{i}.ipynb" for i in range(13)],
    "trials_computed": 426,
    "trials_cached": 207,
}
#: A cold tiny run on a loaded machine: nearly all of it the notebooks' fixed costs.
TINY_RUN = {**FULL_RUN, "profile": "tiny", "wall_time_s": 606.4, "trials_computed": 48, "trials_cached": 24}


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """A copy of params/ with a 'long' profile (hours) and a 'huge' one (weeks), read as params/."""
    root = tmp_path / "params"
    shutil.copytree(paths.PARAMS, root)
    (root / "profiles" / "long.yaml").write_text("n_trials: 200\nbaseline_n_trials: 200\n")
    (root / "profiles" / "huge.yaml").write_text(
        "n_trials: 10000\nn_updates: 1000\nbaseline_n_trials: 10000\n"
    )
    monkeypatch.setattr(paths, "PARAMS", root)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    return root


def _report(tmp_path, *records):
    report = tmp_path / "report"
    (report / "logs").mkdir(parents=True, exist_ok=True)
    (report / "logs" / "reproduce.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return report


def _resolved(probe=False):
    """Every profile's resolved runs, as resolve-all hands them to the estimate."""
    found = params.check_all("full", probe=probe)
    return {name: list(by_run.values()) for name, by_run in found.items()}


def _resolve_all(tmp_path, profile, *extra):
    out = tmp_path / "resolved"
    return params.main(["resolve-all", "--profile", profile, "--outdir", str(out), *extra]), out


def test_trials_x_updates_counts_every_local_run():
    runs = _resolved()["full"]
    work, counted, per_worker = estimate.trial_updates(runs, cores=2)
    expected = sum(
        (
            chapter10.planned_trials(v)
            if "flagged_cells" in v
            else v.get("n_trials", 1) + v.get("baseline_n_trials", 0)
        )
        * v["n_updates"]
        for v in runs
        if "n_updates" in v
    )
    assert work == expected and counted == sum("n_updates" in v for v in runs)
    assert work / 2 <= per_worker <= work
    remote = [{**v, "scheduler": "tcp://host:8786"} for v in runs]
    assert estimate.trial_updates(remote, cores=2)[:2] == (0, 0)  # its trials run on the cluster


@pytest.mark.parametrize("records", [(), (TINY_RUN,), (FULL_RUN,), (FULL_RUN, TINY_RUN)])
def test_the_full_profile_prints_and_asks_nothing(tmp_path, monkeypatch, capsys, records):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    report = _report(tmp_path, *records)
    assert estimate.estimate("full", _resolved(), report).hours < estimate.PRINT_HOURS
    code, out = _resolve_all(tmp_path, "full", "--estimate", str(report))
    assert code == 0 and capsys.readouterr() == (
        f"parameters: {N_RUNS} runs checked under 3 profiles; {N_RUNS} resolved files for 'full' changed\n",
        "",
    )
    assert len(list(out.rglob("*.yaml"))) == N_RUNS


def test_the_cost_comes_from_the_latest_run_that_measured_trials(tmp_path, tree):
    resolved = _resolved()
    work = {name: estimate.trial_updates(runs, 2)[0] for name, runs in resolved.items()}
    measured = {**FULL_RUN, "started_at": "2026-12-21T09:00:00+00:00", "wall_time_s": 2000.0}
    records = [FULL_RUN, measured, TINY_RUN]
    cost, basis = estimate.cost_per_trial_update(records, work, 2)
    assert cost == pytest.approx(2000.0 * 2 / work["full"])
    assert basis == "measured: the PROFILE=full run of 2026-12-21T09:00:00+00:00, 2,000 s"
    assert estimate.estimate("long", resolved, _report(tmp_path, *records)).cpu_s_per_trial_update == cost
    skipped = [
        TINY_RUN,  # too small: its time is the notebooks' fixed costs
        {**measured, "cpu_count": 8},  # another machine
        {**measured, "notebooks_rebuilt": ["ch1.ipynb"]},  # a partial rebuild
        {**measured, "trials_computed": 10, "trials_cached": 600},  # mostly read from the cache
        {**measured, "profile": "gone"},  # a profile since removed
        {"profile": "full"},  # a damaged record
    ]
    for rec in skipped:
        assert estimate.cost_per_trial_update([rec], work, 2) == (
            estimate.DEFAULT_CPU_S_PER_TRIAL_UPDATE,
            "the default: the full profile's cost on 2 cores, no large run recorded",
        ), rec


def test_a_run_of_hours_prints_its_estimate_and_starts(tmp_path, tree, capsys):
    est = estimate.estimate("long", _resolved(), tmp_path / "report")
    assert estimate.PRINT_HOURS < est.hours < estimate.CONFIRM_HOURS
    code, out = _resolve_all(tmp_path, "long", "--estimate", str(tmp_path / "report"))
    said, err = capsys.readouterr()
    assert (
        code == 0
        and err == ""
        and said.startswith(f"estimate: {est.text()}\nparameters: {N_RUNS} runs checked")
    )
    assert said.startswith(f"estimate: PROFILE=long has {est.trial_updates:,} trials x updates over ")
    assert f"about {est.hours:,.1f} hours on this machine" in said
    assert len(list(out.rglob("*.yaml"))) == N_RUNS


def test_a_run_past_a_day_stops_unless_confirmed(tmp_path, tree, capsys):
    report = str(tmp_path / "report")
    est = estimate.estimate("huge", _resolved(), tmp_path / "report")
    assert est.hours > estimate.CONFIRM_HOURS
    code, out = _resolve_all(tmp_path, "huge", "--estimate", report)
    assert code == estimate.EXIT_UNCONFIRMED and not out.exists()  # nothing written, nothing started
    assert capsys.readouterr() == (
        "",
        f"error: {est.text()}; that is more than 24 hours, so nothing was started: run "
        "`make reproduce PROFILE=huge CONFIRM=1` to start it anyway\n",
    )
    code, out = _resolve_all(tmp_path, "huge", "--estimate", report, "--confirm")
    said, err = capsys.readouterr()
    assert code == 0 and err == "" and said.startswith(f"estimate: {est.text()}\nparameters: {N_RUNS} runs")
    assert len(list(out.rglob("*.yaml"))) == N_RUNS


def test_without_estimate_resolve_all_prints_and_asks_nothing(tmp_path, tree, capsys):
    """``make check-params`` and a single chapter's build resolve without the estimate."""
    code, _ = _resolve_all(tmp_path, "huge")
    assert code == 0 and capsys.readouterr().out.startswith(f"parameters: {N_RUNS} runs checked")
