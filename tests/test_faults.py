"""Fault injection: what a crash and an attacker would do to a run, and what the run must do about it.

- kills (SIGKILL) at random points of a trial run: the cache never holds a half entry, and a resumed run
  gives the same results;
- damaged cache entries (truncated, edited, forged, pickled, crafted to name code): each is reported by
  name and recomputed, and none runs anything;
- malformed parameter files (the issue's 43 kinds and a few more): each is refused, naming the file,
  before anything is written or any kernel starts;
- the notebook executor interrupted (SIGINT to its process group) or failing: no target is left behind;
- an interrupted ``make reproduce PROFILE=tiny`` resumed gives the tables of an uninterrupted run (slow).

Each test prints its counts (run with ``-s`` to see them), e.g. "46 malformed files tried, 46 refused".
"""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import nbformat
import numpy as np
import pytest
from conftest import FILL, HOSTILE, default_sigint, fill_disk_under, make_reproduce, on_a_full_disk

from sarl_lib import files, paths
from sarl_lib.runs import cache, execute, params, provenance, runlog, trials

PY = sys.executable


# -- kills during a trial run -------------------------------------------------------------------------------
TRIAL_SCRIPT = textwrap.dedent("""
    import dataclasses, sys
    import numpy as np
    from sarl_lib.runs import trials

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Cfg:
        seed: int = 0

    def trial(cfg, expert):
        rng = np.random.default_rng(cfg.seed)
        traj = rng.standard_normal((250_000, 2))
        return {"traj": traj, "distance": float(rng.random()), "n": int(cfg.seed % 7)}

    if __name__ == "__main__":
        trials.run_trials(Cfg(), None, n_trials=int(sys.argv[2]), master_seed=3, cache_dir=sys.argv[1],
                          trial_fn=trial, n_jobs=1, progress=False)
""")


def _entries_complete(folder: Path) -> int:
    """Parse every entry in ``folder`` fully (checksum, arrays, result); returns how many there are."""
    found = sorted(folder.glob(f"*{cache.SUFFIX}"))
    for path in found:
        result = cache.parse_entry(path.read_bytes())  # raises on half an entry
        assert result["traj"].shape == (250_000, 2)
    return len(found)


def _count(folder: Path) -> int:
    return len(list(folder.glob(f"*{cache.SUFFIX}"))) if folder.exists() else 0


@pytest.mark.slow
def test_kills_during_a_trial_run_never_leave_half_an_entry(tmp_path):
    """Each kill is placed by the run's progress, not by the clock (a fast machine finishes 12 trials in the
    time a fixed sleep waits): after start-up, after 0-2 more entries have landed, 0-30 ms into the next trial
    (a trial draws and writes 4 MB: the kill lands in its computation or in its write)."""
    script = tmp_path / "fault_trial.py"
    script.write_text(TRIAL_SCRIPT)
    folder, rng, n_trials, rounds = tmp_path / "cache", random.Random(9), 60, 8
    env = {**os.environ, "PYTHONPATH": str(paths.ROOT)}
    kills = 0
    for k in range(rounds):
        proc = subprocess.Popen(
            [PY, str(script), str(folder), str(n_trials)],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        if k == 0:  # during start-up
            time.sleep(rng.uniform(0.0, 0.5))
        else:
            target, deadline = _count(folder) + rng.randint(0, 2), time.monotonic() + 300
            while _count(folder) < target and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.002)
            time.sleep(rng.uniform(0.0, 0.03))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait()
        _entries_complete(folder) if folder.exists() else 0
    kept = _entries_complete(folder) if folder.exists() else 0
    subprocess.run([PY, str(script), str(folder), str(n_trials)], env=env, check=True, capture_output=True)
    assert _entries_complete(folder) == n_trials
    leftovers = list(folder.glob(".*.tmp"))
    print(
        f"\n{kills} kills during a trial run; {kept} entries on disk after them, all complete; resumed run "
        f"completed {n_trials}; {len(leftovers)} temporary files left (never read)"
    )
    assert kills == rounds and kept < n_trials


# -- damaged and malicious cache entries
# -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True, kw_only=True)
class Cfg:
    seed: int = 0


def fake_trial(cfg, expert):
    rng = np.random.default_rng(cfg.seed)
    return {
        "final_traj": rng.standard_normal((800, 2)),
        "viapoint_distance": 0.00105 + rng.random() * 1e-3,
        "history": ({"true_return": -1.0},),
    }


def _forged(inputs, tree, arrays=b"", sizes=()) -> bytes:
    """An entry with a valid checksum around a crafted tree (what an attacker who read cache.py could
    write)."""
    import hashlib

    head = json.dumps({"inputs": inputs, "result": tree, "arrays": list(sizes)}).encode()
    payload = head + b"\n" + arrays
    return (
        b"%s %d %s\n" % (cache.MAGIC, cache.CACHE_FORMAT, hashlib.sha256(payload).hexdigest().encode())
        + payload
    )


class _Boom:
    def __reduce__(self):
        return (os.system, (f"touch {MARKER}",))


MARKER = Path("/nonexistent")


def _damages(path: Path, inputs: dict, marker: Path):
    raw = path.read_bytes()
    head_end = raw.index(b"\n") + 1
    text = raw.decode("latin-1")
    number = text[text.index('"viapoint_distance":') + 20 :].split(",")[0].split("}")[0]
    obj_npy = (
        b"\x93NUMPY\x01\x00v\x00{'descr': '|O', 'fortran_order': False, 'shape': (1,), }" + b" " * 50 + b"\n"
    )
    yield "empty file", b""
    for cut in (5, head_end - 1, head_end, head_end + 10, len(raw) // 2, len(raw) - 1):
        yield f"truncated to {cut} bytes", raw[:cut]
    yield "a number edited (viapoint distance -> 0.5)", text.replace(number, "0.5", 1).encode("latin-1")
    yield "one bit flipped in an array", raw[:-100] + bytes([raw[-100] ^ 1]) + raw[-99:]
    yield "checksum replaced", raw[: head_end - 65] + b"0" * 64 + b"\n" + raw[head_end:]
    yield "other format number", raw.replace(b"SARL-TRIAL 2", b"SARL-TRIAL 9", 1)
    yield "garbage", os.urandom(len(raw))
    yield "a pickle that runs a command", pickle.dumps(_Boom())
    yield "forged: valid checksum, other inputs", _forged({**inputs, "seed": -1}, {"x": 1})
    yield (
        "forged: a class outside sarl_lib",
        _forged(inputs, {"$": "dataclass", "class": "os:system", "fields": {}}),
    )
    yield (
        "forged: a sarl_lib function as a class",
        _forged(inputs, {"$": "dataclass", "class": "sarl_lib.runs.execute:main", "fields": {}}),
    )
    yield "forged: an object array", _forged(inputs, {"$": "array", "i": 0}, obj_npy, [len(obj_npy)])
    yield "forged: an unknown tag", _forged(inputs, {"$": "eval", "v": "__import__('os')"})
    yield "forged: array index out of range", _forged(inputs, {"$": "array", "i": 5})


def test_damaged_and_malicious_cache_entries_are_detected_and_recomputed(tmp_path, monkeypatch):
    global MARKER
    MARKER = tmp_path / "code-ran"
    monkeypatch.setattr(cache, "library_hash", lambda entry, *a, **k: "pinned")

    folder = tmp_path / "cache"
    first = trials.run_trials(
        Cfg(),
        None,
        n_trials=1,
        master_seed=4,
        cache_dir=folder,
        trial_fn=fake_trial,
        n_jobs=1,
        progress=False,
    )
    path = cache.cache_path(first.keys[0], folder)
    inputs = cache.key_inputs(Cfg(seed=first.seeds[0]), None, fake_trial, "pinned")
    good = path.read_bytes()
    tried = detected = 0
    for what, raw in list(_damages(path, inputs, MARKER)):
        path.write_bytes(raw)
        tried += 1
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            again = trials.run_trials(
                Cfg(),
                None,
                n_trials=1,
                master_seed=4,
                cache_dir=folder,
                trial_fn=fake_trial,
                n_jobs=1,
                progress=False,
            )
        named = any(path.name in str(w.message) for w in caught)
        if again.n_computed == 1 and named:
            detected += 1
        else:
            pytest.fail(f"damage not detected: {what}")
        np.testing.assert_array_equal(again.results[0]["final_traj"], first.results[0]["final_traj"])
        assert path.read_bytes() == good, f"{what}: the entry was not replaced by a good one"
    # a pickle dropped beside the entries under the name the old cache used is never opened
    (folder / f"{first.keys[0]}.pkl").write_bytes(pickle.dumps(_Boom()))
    trials.run_trials(
        Cfg(),
        None,
        n_trials=1,
        master_seed=4,
        cache_dir=folder,
        trial_fn=fake_trial,
        n_jobs=1,
        progress=False,
    )
    assert not MARKER.exists(), "a cache file ran code"
    print(f"\n{tried} damaged cache entries, {detected} detected (named and recomputed); 0 ran code")


# -- malformed parameter files
# ------------------------------------------------------------------------------------
CH6 = "ch6_experiments/viapoint_computer.yaml"
CH2 = "ch2_policy_learning.yaml"
CH4 = "ch4_active_reward_learning.yaml"


def _set(rel: str, key: str, value: str, block: str = "full"):
    """Edit: put ``key: value`` (YAML text) into ``block`` of run file ``rel``, replacing an existing line."""

    def edit(root: Path) -> str:
        path = root / rel
        lines = path.read_text().splitlines()
        start = (
            next(i for i, l in enumerate(lines) if l.startswith(f"{block}:"))
            if any(l.startswith(f"{block}:") for l in lines)
            else None
        )
        if start is None:
            lines += [f"{block}:", f"  {key}: {value}"]
        else:
            for i in range(start + 1, len(lines)):
                if lines[i].startswith(f"  {key}:"):
                    lines[i] = f"  {key}: {value}"
                    break
                if lines[i] and not lines[i].startswith(" "):
                    lines.insert(i, f"  {key}: {value}")
                    break
            else:
                lines.append(f"  {key}: {value}")
        path.write_text("\n".join(lines) + "\n")
        return path.name

    return edit


def _raw(rel: str, data: bytes | str):
    def edit(root: Path) -> str:
        path = root / rel
        path.write_bytes(data if isinstance(data, bytes) else data.encode())
        return path.name

    return edit


def _append(rel: str, text: str):
    def edit(root: Path) -> str:
        path = root / rel
        path.write_text(path.read_text() + text)
        return path.name

    return edit


def _append_bytes(rel: str, data: bytes):
    def edit(root: Path) -> str:
        path = root / rel
        path.write_bytes(path.read_bytes() + data)
        return path.name

    return edit


def _drop(rel: str, key: str):
    def edit(root: Path) -> str:
        path = root / rel
        path.write_text(
            "".join(l for l in path.read_text().splitlines(True) if not l.startswith(f"  {key}:"))
        )
        return path.name

    return edit


def _directory(rel: str):
    def edit(root: Path) -> str:
        (root / rel).mkdir()
        return Path(rel).name

    return edit


def malformed() -> list[tuple[str, object]]:
    """(what, edit) pairs; ``edit(params_root)`` breaks one thing and returns the name the error must give."""
    q, t = "profiles/quick.yaml", "profiles/tiny.yaml"
    kinds = [
        ("profile: misspelt key", _append(q, "n_trails: 2\n")),
        ("profile: misspelt key (tiny)", _append(t, "n_update: 2\n")),
        ("profile: duplicate key", _append(t, "n_trials: 3\n")),
        ("profile: not UTF-8", _raw(t, b"n_trials: 2\n# caf\xe9\n")),
        ("profile: not a mapping", _raw(t, "- n_trials\n- 2\n")),
        ("profile: not YAML", _raw(t, "n_trials: [2\n")),
        ("profile: value out of range", _raw(t, "n_trials: 0\n")),
        ("profile: value of the wrong type", _raw(t, "n_updates: '3'\n")),
        ("profile: sets the reserved key", _raw(t, "profile: full\n")),
        ("profile: a directory where a profile file is", _directory("profiles/huge.yaml")),
        ("run: misspelt key in full", _set(CH6, "n_trails", "2")),
        ("run: misspelt key in a profile block", _set(CH6, "n_trails", "2", block="tiny")),
        ("run: duplicate key in full", _append(CH6, "  n_trials: 3\n")),
        ("run: not UTF-8", _append_bytes(CH6, b"# \xff\xfe\n")),
        ("run: bad full value hidden by the profile", _set(CH6, "n_trials", "0")),
        ("baseline_n_trials: 0", _set(CH6, "baseline_n_trials", "0")),
        ("baseline_n_trials: -3", _set(CH6, "baseline_n_trials", "-3")),
        ("baseline_w_point: -5", _set(CH6, "baseline_w_point", "-5")),
        ("baseline_w_plane: .nan", _set(CH6, "baseline_w_plane", ".nan")),
        ("gp_max_iter: -5", _set(CH4, "gp_max_iter", "-5")),
        ("expert_noise: bogus", _set(CH4, "expert_noise", "bogus")),
        ("protocol_single: bogus", _set(CH6, "protocol_single", "bogus")),
        ("protocol_multi: a single-GP protocol", _set(CH6, "protocol_multi", "viapoint_single")),
        ('scheduler: "not an address"', _set(CH6, "scheduler", '"not an address"')),
        ("scheduler: port out of range", _set(CH2, "scheduler", '"tcp://127.0.0.1:70000"')),
        ("n_trials: .inf", _set(CH6, "n_trials", ".inf")),
        ("w_point: 1e400", _set(CH6, "w_point", "1e400")),
        ("sigma_single: 1e400", _set(CH6, "sigma_single", "1e400")),
        ("n_trials: 10**12", _set(CH6, "n_trials", str(10**12))),
        ("n_jobs: 10**6", _set(CH6, "n_jobs", str(10**6))),
        ("n_jobs: 0", _set(CH2, "n_jobs", "0")),
        ("task: bogus", _set(CH6, "task", "bogus")),
        ("experiment: bogus", _set(CH6, "experiment", "bogus")),
        ("expert: bogus", _set(CH6, "expert", "bogus")),
        ("noise_single: bogus", _set(CH6, "noise_single", "bogus")),
        ("sigma_single: -1", _set(CH6, "sigma_single", "-1")),
        ("tol_single: 0", _set(CH6, "tol_single", "0")),
        ("master_seed: -1", _set(CH2, "master_seed", "-1")),
        ("n_updates: 2.5", _set(CH6, "n_updates", "2.5")),
        ('variance_features: "yes"', _set(CH6, "variance_features", '"yes"')),
        ("use_sessions: 1", _set(CH6, "use_sessions", "1")),
        ("missing key in full", _drop(CH6, "n_updates")),
        ("unknown top-level block", _append(CH6, "fast:\n  n_trials: 1\n")),
        ("missing full block", _raw(CH2, "tiny:\n  n_trials: 1\n")),
        ("run sets the reserved key", _set(CH2, "profile", "full")),
        ("empty run file", _raw(CH2, "")),
        ("a directory named like a run file", _directory("ch6_experiments/extra.yaml")),
    ]
    return kinds


@pytest.mark.slow
def test_malformed_parameter_files_are_refused_before_anything_runs(tmp_path, tcp_endpoint):
    kinds = malformed()
    closed, foreign = tcp_endpoint(None), tcp_endpoint(b"\xff" * 64)
    kinds += [
        ("scheduler: nothing listening", _set(CH2, "scheduler", f'"tcp://127.0.0.1:{closed}"')),
        ("scheduler: not a dask scheduler", _set(CH2, "scheduler", f'"tcp://127.0.0.1:{foreign}"')),
    ]
    refused, failures = 0, []
    for i, (what, edit) in enumerate(kinds):
        root = tmp_path / f"p{i}"
        shutil.copytree(paths.PARAMS, root)
        name = edit(root)
        out = tmp_path / f"out{i}"
        try:
            params.resolve_all("tiny", out, params_dir=root)
        except params.ParamsError as exc:
            if name in str(exc) and not out.exists():
                refused += 1
                continue
            failures.append(f"{what}: refused without naming {name} or after writing: {exc}")
            continue
        except Exception as exc:  # noqa: BLE001 -- a raw traceback is a failure of the checker
            failures.append(f"{what}: raw {type(exc).__name__}: {exc}")
            continue
        failures.append(f"{what}: accepted")
    print(
        f"\n{len(kinds)} malformed parameter files tried, {refused} refused naming the file before any "
        "kernel (nothing written)"
    )
    assert not failures, "\n".join(failures)
    # and the untouched tree passes
    assert params.resolve_all("tiny", tmp_path / "good", params_dir=paths.PARAMS, probe=False) is not None


# -- the notebook executor
# ----------------------------------------------------------------------------------------
def _demo_notebook(path: Path) -> Path:
    nb = nbformat.v4.new_notebook(
        metadata={"kernelspec": {"name": "python3", "display_name": "P", "language": "python"}}
    )
    cell = nbformat.v4.new_code_cell("mode = 'ok'\nwait = 0.0")
    cell.metadata["tags"] = ["parameters"]
    nb.cells = [
        cell,
        nbformat.v4.new_code_cell(
            "import os, sys, time\nprint('cell output'); print('a warning', file=sys.stderr)\n"
            "os.write(1, b'pybullet build time: (fd-level banner)\\n')\n"
            'open(os.environ[\'SARL_PROGRESS_FILE\'], \'a\').write(\'{"name": "x", "done": 3, "total": '
            "3}\\n')\n"
            "time.sleep(wait)\nif mode == 'fail': raise ValueError('boom')"
        ),
    ]
    nbformat.write(nb, path)
    return path


def _execute(tmp_path: Path, mode: str, wait: float, interrupt_after: float | None = None):
    tmp_path = tmp_path / f"{mode}-{wait}"
    tmp_path.mkdir()
    nb = _demo_notebook(tmp_path / "demo.ipynb")
    values = tmp_path / f"{mode}.yaml"
    values.write_text(f"mode: {mode}\nwait: {wait}\n")
    out, log = tmp_path / "out" / "demo.ipynb", tmp_path / "logs" / "demo.log"
    out.parent.mkdir(exist_ok=True)
    out.write_text("an old, finished notebook")  # a previous run's target: must not survive a failed rebuild
    cmd = [
        PY,
        "-m",
        "sarl_lib.runs.execute",
        "run",
        "--stem",
        "ch9_demo",
        "--notebook",
        str(nb),
        "--params",
        str(values),
        "--output",
        str(out),
        "--log",
        str(log),
    ]
    env = {**os.environ, "SARL_REPORT_DIR": str(tmp_path / "report")}
    proc = subprocess.Popen(
        cmd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=default_sigint,
    )
    if interrupt_after is not None:
        deadline = time.monotonic() + 300
        while "cell output" not in (log.read_text() if log.exists() else "") and time.monotonic() < deadline:
            time.sleep(0.5)
        time.sleep(interrupt_after)
        os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=600)
    return proc.returncode, out, log, stdout + stderr


@pytest.mark.slow
def test_the_executor_leaves_no_target_when_interrupted_or_failed_and_stays_quiet(tmp_path):
    code, out, log, said = _execute(tmp_path, "ok", 0.0)
    assert code == 0 and nbformat.read(out, as_version=4).cells[-1].outputs, said
    lines = said.strip().splitlines()
    assert len(lines) == 2 and lines[0].endswith("ch9 demo: started") and "ch9 demo: 3 trials," in lines[1], (
        said
    )
    text = log.read_text()
    assert "cell output" in text and "a warning" in text and "fd-level banner" in text  # only in the log
    assert not _temporaries(out.parent.parent)
    code, out, log, said = _execute(tmp_path, "fail", 0.0)
    assert code == 1 and not out.exists() and "FAILED" in said and "boom" in said
    assert "notebook failed" in log.read_text() and "boom" in log.read_text(), "the traceback is in the log"
    assert log.with_suffix(".failed.ipynb").exists(), (
        "the cells run up to the failure are kept beside the log"
    )
    assert not _temporaries(out.parent.parent)
    code, out, log, said = _execute(tmp_path, "ok", 60.0, interrupt_after=1.0)
    assert code != 0 and not out.exists(), said
    assert not _temporaries(out.parent.parent), "a half-run notebook or a progress file was left behind"
    print("\nexecutor: 1 success, 1 failure, 1 interrupt; 0 targets left by the failure and the interrupt")


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*") if files.is_temporary(p)]


# -- a full disk under report/
# ------------------------------------------------------------------------------------------
def test_provenance_on_a_full_disk_names_the_file_and_changes_nothing(tmp_path, monkeypatch):
    """Both provenance writers go through the atomic writer: a full disk names the file and leaves no
    temporary file, no half line in the run history and the old files as they were."""
    report = tmp_path / "report"
    (report / "logs").mkdir(parents=True)
    (report / "logs" / "reproduce.jsonl").write_text('{"profile": "tiny"}\n')
    before = {p: p.read_bytes() for p in report.rglob("*") if p.is_file()}
    fill_disk_under(monkeypatch, report, room=100)
    with pytest.raises(files.DiskFullError, match=r"disk full while writing .*ch9_demo\.provenance\.json"):
        provenance.Provenance("ch9_demo", {"n": 1}).write(report / "ch9_demo.provenance.json")
    with pytest.raises(files.DiskFullError, match=r"disk full while writing .*reproduce\.jsonl"):
        provenance.record_reproduce(time.time(), "tiny", report=report)
    assert {p: p.read_bytes() for p in report.rglob("*") if p.is_file()} == before


def test_a_failed_run_keeps_its_notebook_only_whole(tmp_path, monkeypatch):
    """The cells a failed run executed are kept beside its log only as a whole notebook: not when papermill's
    last save was cut short, and not half-written when the disk fills while they are kept."""
    failed = tmp_path / "logs" / "ch9_demo.failed.ipynb"
    whole = nbformat.writes(nbformat.v4.new_notebook()).encode()
    assert "cut short" in execute._keep_failed([whole[: len(whole) // 2]], failed) and not failed.exists()
    assert "no notebook" in execute._keep_failed([], failed) and not failed.exists()
    said = execute._keep_failed([whole], failed)
    assert "ch9_demo.failed.ipynb" in said and failed.read_bytes() == whole
    failed.unlink()
    fill_disk_under(monkeypatch, tmp_path, room=10)
    said = execute._keep_failed([whole], failed)
    assert "disk full while writing" in said and "ch9_demo.failed.ipynb" in said
    assert list((tmp_path / "logs").iterdir()) == []


FULL_DISK_DRIVER = (
    FILL
    + """
import json, subprocess, sys
from sarl_lib.runs import provenance

def whole(p):
    try:
        return p.suffix not in (".ipynb", ".json") or bool(json.loads(p.read_bytes()))
    except ValueError:
        return False

disk, notebook = Path(sys.argv[1]), sys.argv[2]
report = disk / "report"
(report / "logs").mkdir(parents=True)
out = {}
for room in (8192, 0):
    (disk / "params.yaml").write_text(f"disk: {str(disk)!r}\\nroom: {room}\\n")
    cmd = [sys.executable, "-m", "sarl_lib.runs.execute", "run", "--stem", "ch9_demo", "--notebook", notebook,
           "--params", str(disk / "params.yaml"), "--output", str(report / "ch9_demo.ipynb"),
           "--log", str(report / "logs" / "ch9_demo.log")]
    env = {**os.environ, "SARL_REPORT_DIR": str(report)}
    run = subprocess.run(cmd, capture_output=True, text=True, env=env)
    found = {str(p.relative_to(report)): whole(p) for p in sorted(report.rglob("*")) if p.is_file()}
    out[room] = {"code": run.returncode, "said": run.stdout + run.stderr, "files": found}
fill(disk)
try:
    provenance.Provenance("ch9_demo", {}).write(report / "ch9_demo.provenance.json")
except OSError as exc:
    out["provenance"] = f"{type(exc).__name__}: {exc}"
out["left"] = sorted(str(p.relative_to(disk)) for p in disk.rglob("*") if p.is_file())
print(json.dumps(out))
"""
)


def _filling_notebook(path: Path) -> Path:
    """A notebook that fills the disk ``disk`` but for ``room`` bytes, then writes a table on it."""
    nb = nbformat.v4.new_notebook(
        metadata={"kernelspec": {"name": "python3", "display_name": "P", "language": "python"}}
    )
    cell = nbformat.v4.new_code_cell("disk = ''\nroom = 0")
    cell.metadata["tags"] = ["parameters"]
    nb.cells = [
        cell,
        nbformat.v4.new_code_cell(FILL + "fill(disk, room)"),
        nbformat.v4.new_code_cell(
            "from sarl_lib import files\n"
            "files.atomic_write(Path(disk, 'report', 'tables', 'table-6-2.csv'), 'x' * 100_000)"
        ),
    ]
    nbformat.write(nb, path)
    return path


@pytest.mark.slow
def test_a_full_disk_under_the_report_names_the_file_and_keeps_no_truncated_notebook(tmp_path):
    """On a real full disk (a 1 MB tmpfs, where one can be mounted): a notebook whose table does not fit
    fails naming the table, and its executed cells are kept whole; when papermill's own save of the
    notebook does not fit, the failure names the notebook and nothing truncated is kept. Nothing temporary is
    left, and the provenance writer raises DiskFullError, not a bare OSError."""
    notebook = _filling_notebook(tmp_path / "fill.ipynb")
    proc = on_a_full_disk(
        tmp_path / "disk", [PY, "-c", FULL_DISK_DRIVER, str(tmp_path / "disk"), str(notebook)]
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    room, none = seen["8192"], seen["0"]
    assert room["code"] == 1 and "DiskFullError" in room["said"] and "table-6-2.csv" in room["said"], room
    assert room["files"].get("logs/ch9_demo.failed.ipynb") is True, room  # kept, and whole
    assert none["code"] == 1 and "disk full while writing" in none["said"], none
    assert "ch9_demo.ipynb" in none["said"].split("disk full while writing")[1].split(";")[0], none
    for files_left in (room["files"], none["files"]):
        assert "ch9_demo.ipynb" not in files_left and all(files_left.values()), (
            files_left
        )  # nothing cut short
        assert not [name for name in files_left if files.is_temporary(name)], files_left
    assert "logs/ch9_demo.failed.ipynb" not in none["files"], none
    assert (
        seen["provenance"].startswith("DiskFullError: ") and "ch9_demo.provenance.json" in seen["provenance"]
    )
    assert not [name for name in seen["left"] if files.is_temporary(name) or "provenance" in name], seen[
        "left"
    ]
    print(
        "\nfull disk: a table that did not fit and a notebook that did not fit, each named; nothing cut short"
    )


# -- make reproduce, interrupted and resumed
# ------------------------------------------------------------------
def _tables(report: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((report / "tables").glob("*"))}


@pytest.mark.slow
def test_interrupted_make_reproduce_then_resume_gives_the_uninterrupted_tables(tmp_path, tiny_report):
    straight, lines = tiny_report.report, tiny_report.lines
    assert lines[-1].startswith("open ") and "index.html" in lines[-1]
    print(f"\nmake reproduce PROFILE=tiny printed {len(lines)} lines")
    resumed = tmp_path / "resumed"
    proc = make_reproduce(resumed, tmp_path / "cache-b", ratings=tiny_report.ratings)
    deadline = time.monotonic() + 3600
    while not (resumed / "ch2_policy_learning.ipynb").exists() and time.monotonic() < deadline:
        time.sleep(1)
    time.sleep(random.Random(1).uniform(5, 20))
    os.killpg(proc.pid, signal.SIGINT)
    proc.communicate(timeout=600)
    assert proc.returncode != 0
    for nb in resumed.rglob("*.ipynb"):  # every notebook left is a finished one
        assert not nb.name.startswith("."), f"partial notebook {nb}"
        assert all(
            c.get("outputs") is not None
            for c in nbformat.read(nb, as_version=4).cells
            if c.cell_type == "code"
        )
    kept = sorted(p.relative_to(resumed).as_posix() for p in resumed.rglob("*.ipynb"))
    proc = make_reproduce(resumed, tmp_path / "cache-b", ratings=tiny_report.ratings)
    said, _ = proc.communicate(timeout=7200)
    assert proc.returncode == 0, said[-3000:]
    assert _tables(resumed) == _tables(straight)
    print(
        f"interrupted after {len(kept)} notebooks; the resumed run's {len(_tables(straight))} table files "
        "are "
        "byte-identical to the uninterrupted run's"
    )


@pytest.mark.slow
def test_a_reproduce_times_its_floor_before_every_notebook_and_counts_the_lowest(tiny_report):
    """The run's log holds the start timing, one sample per notebook (written by each notebook's executor)
    and the end timing; the run's record counts the samples and takes the lowest of all as its floor."""
    records = runlog.read_log(tiny_report.report / "logs" / "rollouts.jsonl")
    notebooks = [nb for nb in tiny_report.report.rglob("*.ipynb") if not nb.name.startswith(".")]
    samples = [r["floor_per_rollout_s"] for r in records if r["event"] == "sample"]
    assert records[0]["event"] == "start" and records[-1]["event"] == "end"
    assert len(samples) == len(notebooks) >= 13 and all(t > 0.0 for t in samples)
    run = json.loads((tiny_report.report / "logs" / "reproduce.jsonl").read_text().splitlines()[-1])
    lowest = min([records[0]["floor_per_rollout_s"], records[-1]["floor_per_rollout_s"], *samples])
    assert run["floor_samples"] == len(samples) and run["floor_per_rollout_s"] == round(lowest, 6)


# -- a session change rebuilds what used it ---------------------------------------------------------------
def _rerun(report: Path, cache_dir: Path, ratings: Path) -> tuple[list[str], str]:
    """``make reproduce`` once more on ``report``: the notebooks it rebuilt and what it printed."""
    proc = make_reproduce(report, cache_dir, ratings=ratings)
    said, _ = proc.communicate(timeout=3600)
    assert proc.returncode == 0, said[-3000:]
    run = json.loads((report / "logs" / "reproduce.jsonl").read_text().splitlines()[-1])
    return sorted(run["notebooks_rebuilt"]), said


@pytest.mark.slow
def test_every_session_not_used_is_one_line_of_make_reproduce(tiny_report):
    """One line per refused or unfinished ``ratings/*.jsonl``, naming it and why, printed once per run."""
    lines = [line for line in tiny_report.lines if " is not used: " in line]
    named = sorted(line.split(" is not used: ")[0].rsplit("/", 1)[-1] for line in lines)
    assert named == sorted(["bob.jsonl", "carol.jsonl", "x.jsonl", f"{HOSTILE['name']}.jsonl"]), lines
    assert all(line.startswith("warning: ") for line in lines)
    x = next(line for line in lines if "/x.jsonl is not used" in line)
    assert "is not a sarl rating session" in x and HOSTILE["bytes"] in x
    bob = next(line for line in lines if "/bob.jsonl is not used" in line)
    assert bob.endswith("unfinished (1 rating(s) so far)")


@pytest.mark.slow
def test_a_session_change_rebuilds_the_runs_that_used_it_and_no_change_rebuilds_nothing(
    tmp_path, tiny_report
):
    """Damaging, then deleting the session the viapoint human-expert run replayed rebuilds the three
    human-expert runs, chapter 9 (whose costs are the sessions' recorded seconds where they timed their
    queries) and chapter 7 (which gathers them); an unchanged ratings folder rebuilds nothing. On a
    copy of the tiny report (``copy2`` keeps the times Make compares) with the same ratings folder, restored
    afterwards."""
    report, cache_dir, ratings = tmp_path / "report", tmp_path / "cache", tiny_report.ratings
    shutil.copytree(tiny_report.report, report, symlinks=True)
    shutil.copytree(tiny_report.cache, cache_dir, symlinks=True)
    stamp = report / "logs" / "ratings.json"
    caption = report / "tables" / "table-6-3.md"
    assert "recorded sessions alice.jsonl" in caption.read_text()
    before = stamp.stat().st_mtime_ns
    rebuilt, said = _rerun(report, cache_dir, ratings)
    assert rebuilt == [] and stamp.stat().st_mtime_ns == before, said[-3000:]
    used = sorted(
        f"ch6_experiments/{p.stem}.ipynb" for p in (paths.PARAMS / "ch6_experiments").glob("*_human.yaml")
    )
    expected = sorted([*used, "ch7_conclusions.ipynb", "ch9_feedback.ipynb"])
    alice = ratings / "alice.jsonl"
    kept = alice.read_bytes()
    try:
        alice.write_bytes(kept + b'{"event": "rate", "rat')  # a write cut short: refused
        rebuilt, said = _rerun(report, cache_dir, ratings)
        assert rebuilt == expected, said[-3000:]
        assert "alice.jsonl is not used: " in said and "cut short" in said
        assert "recorded sessions alice.jsonl" not in caption.read_text()
        status = {e["file"]: e["status"] for e in json.loads(stamp.read_text())["sessions"]}
        assert status["alice.jsonl"] == "refused"
        alice.unlink()
        rebuilt, said = _rerun(report, cache_dir, ratings)
        assert rebuilt == expected, said[-3000:]
        assert "alice.jsonl" not in stamp.read_text() and "alice.jsonl" not in said
    finally:
        alice.write_bytes(kept)
    print(f"\nsession damaged, then deleted: {len(expected)} notebooks rebuilt each time; unchanged: none")


def test_the_floor_step_of_make_reproduce_prints_one_line_and_no_pybullet_banner(tmp_path):
    """pybullet prints its build time from C at import; the run's first step keeps it off the terminal."""
    proc = subprocess.run(
        [sys.executable, "-m", "sarl_lib.runs.floor", "start", str(tmp_path / "rollouts.jsonl")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pybullet floor: "), lines
    plain = subprocess.run(
        [sys.executable, "-c", "import pybullet"], capture_output=True, text=True, timeout=120
    )
    assert "build time" in plain.stdout + plain.stderr  # the banner this guards against is real
