"""The notebook executor of ``make reproduce``: one notebook per call.

A half-run notebook is never left as done.

``python -m sarl_lib.runs.execute run --stem STEM --notebook NB --params P --output OUT --log LOG`` runs
papermill on ``NB`` with the resolved parameters ``P`` into a temporary file beside ``OUT`` (a unique name of
:func:`sarl_lib.files.atomic_write`) and moves it into place only when every cell succeeded. A failed or
interrupted run (SIGINT to the process group, as Ctrl-C in Make sends, or SIGTERM) removes the temporary file
and the old ``OUT``, so Make rebuilds exactly the notebooks that did not finish; a failed one leaves its
traceback in ``LOG`` and the cells it ran in ``LOG`` with the suffix ``.failed.ipynb`` (beside the log, never
a target), if they are a whole notebook: a notebook cut short by a full disk is not kept. A full disk ends
the run with :class:`sarl_lib.files.DiskFullError` naming the file being written. A kernel that fails to
start on a ZMQ port clash is retried once.

Output: two lines on the terminal per notebook, when it starts and when it ends
(``[3/12] ch6 viaplane_computer: 40 trials, 38 s``), and, on a terminal, one status line with a progress
bar per running notebook (plain occasional lines when stderr is not a terminal). Everything else -- the
papermill cell log, kernel output, pybullet banners, warnings -- goes to ``LOG`` only, because the
executor points its own stdout and stderr (which the kernel inherits) at it. Kernels started here report
trial progress to a file (``$SARL_PROGRESS_FILE``, a scratch file of a unique name beside the log, see
:mod:`sarl_lib.runs.trials`) and run with tqdm disabled, so the executed notebooks hold no progress bars.

``python -m sarl_lib.runs.execute summary --report DIR --profile P`` prints the last line of
``make reproduce``: where to look and the verdict counts of the conclusions table, if there is one.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import logging
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

from sarl_lib import files, paths
from sarl_lib.runs import floor, params, runlog

#: Seconds between two plain progress lines of one notebook when stderr is not a terminal (a line is printed
#: only when trials finished since the last one).
PLAIN_INTERVAL = 300.0
#: Width of a progress bar in characters.
BAR = 12


def label(stem: str) -> str:
    """``"ch6 viaplane_computer"`` for ``"ch6_experiments/viaplane_computer"``, ``"ch2 policy_learning"``
    for ``"ch2_policy_learning"``."""
    notebook, _, run = stem.partition("/")
    chapter, _, rest = notebook.partition("_")
    return f"{chapter} {run or rest}"


def position(stem: str) -> tuple[int, int]:
    """``(k, N)``: the notebook's place among all runs (sorted by stem) and their number."""
    stems = [r.stem for r in params.runs()]
    return (stems.index(stem) + 1 if stem in stems else 0), len(stems)


def read_progress(path: Path) -> tuple[int, int]:
    """``(done, total)`` trials over the experiments a kernel reported to its progress file."""
    latest: dict[str, tuple[int, int]] = {}
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError:
        return 0, 0
    for line in lines:
        try:
            event = json.loads(line)
            latest[str(event["name"])] = (int(event["done"]), int(event["total"]))
        except (ValueError, KeyError, TypeError):
            continue  # a line being written
    return sum(d for d, _ in latest.values()), sum(t for _, t in latest.values())


class Console:
    """Start/end lines and the status line on the terminal (a dup of the original stderr)."""

    def __init__(self, stream: TextIO, status_dir: Path, name: str):
        self.stream, self.tty = stream, stream.isatty()
        self.status_dir, self.name = status_dir, name
        self.lock = threading.Lock()

    def line(self, text: str) -> None:
        with self.lock:
            self.stream.write(("\r\x1b[K" if self.tty else "") + text + "\n")
            self.stream.flush()

    def status(self, done: int, total: int) -> None:
        """Record this notebook's progress; on a terminal redraw the bars of every running notebook."""
        if not self.tty:
            return
        try:
            files.atomic_write(self.status_dir / self.name, json.dumps([done, total, time.time()]))
        except OSError:
            return  # a full disk: no status line, the run goes on
        bars = []
        for entry in sorted(self.status_dir.glob("*")):
            if files.is_temporary(entry):
                continue
            try:
                d, t, when = json.loads(entry.read_text())
            except (OSError, ValueError):
                continue
            if t and time.time() - when < 30:
                fill = int(BAR * d / t)
                bars.append(f"{entry.name} [{'#' * fill}{'.' * (BAR - fill)}] {d}/{t}")
        with self.lock:
            self.stream.write("\r\x1b[K" + "  ".join(bars)[:200])
            self.stream.flush()

    def clear(self) -> None:
        (self.status_dir / self.name).unlink(missing_ok=True)


def _watch(console: Console, progress: Path, stop: threading.Event) -> None:
    last_plain, last = time.monotonic(), None
    while not stop.wait(1.0):
        done, total = read_progress(progress)
        if console.tty:
            console.status(done, total)
        elif done and (done, total) != last and time.monotonic() - last_plain >= PLAIN_INTERVAL:
            console.line(f"      {console.name}: {done}/{total} trials")
            last_plain, last = time.monotonic(), (done, total)


def _execute(args: argparse.Namespace, values: dict[str, Any], tmp: Path, partial: list[bytes]) -> None:
    """Run papermill into ``tmp``; on an exception, append what ``tmp`` holds to ``partial`` first."""
    try:
        _papermill(args, values, tmp)
    except Exception:
        with contextlib.suppress(OSError):
            partial.append(tmp.read_bytes())
        raise


def _keep_failed(partial: list[bytes], failed: Path) -> str:
    """Keep the cells a failed run executed as ``failed`` if they are a whole notebook; says what became of
    them."""
    if not partial or not partial[-1]:
        return "it wrote no notebook"
    try:
        json.loads(partial[-1])
    except ValueError:
        return f"its notebook was cut short ({len(partial[-1])} bytes) and is not kept"
    try:
        files.atomic_write(failed, partial[-1])
    except OSError as exc:
        return f"its notebook is not kept: {exc}"
    return f"the cells it ran are in {paths.relative(failed)}"


def _note(text: str) -> None:
    """Print ``text`` to the log; on a full disk the log loses it and the run goes on."""
    with contextlib.suppress(OSError):
        print(text, flush=True)


def _close_log() -> None:
    """Flush the log; on a full disk drop what it could not take, so the exit code stays the run's."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except OSError:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, stream.fileno())
            os.close(null)
            with contextlib.suppress(OSError):
                stream.flush()


def _papermill(args: argparse.Namespace, values: dict[str, Any], tmp: Path) -> None:
    # late: papermill pulls in nbconvert and jupyter_client; the summary command does not need it
    import papermill

    papermill.execute_notebook(
        str(args.notebook),
        str(tmp),
        parameters=values,
        kernel_name="python3",
        cwd=str(args.cwd),
        log_output=True,
        progress_bar=False,
        execution_timeout=args.execution_timeout,
        start_timeout=args.start_timeout,
    )


def _redirect(log: Path) -> TextIO:
    """Point this process's output at ``log``; return the terminal.

    Point fds 1 and 2 (inherited by the kernel) and Python's streams at ``log``; return the terminal."""
    terminal = os.fdopen(os.dup(2), "w", buffering=1)
    log.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    sys.stdout = os.fdopen(1, "w", buffering=1)
    sys.stderr = os.fdopen(2, "w", buffering=1)
    logging.basicConfig(
        level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(name)s %(message)s", force=True
    )
    return terminal


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def run(args: argparse.Namespace) -> int:
    """Execute one notebook (module docstring); 0 on success, 1 on failure, 130 when interrupted."""
    output, log = Path(args.output), Path(args.log)
    failed = log.with_suffix(".failed.ipynb")
    name = label(args.stem)
    k, n = position(args.stem)
    terminal = _redirect(log)
    console = Console(terminal, paths.ensure(paths.report_dir() / "logs" / ".status"), name)
    signal.signal(signal.SIGTERM, _interrupt)
    for stale in (output, failed):
        stale.unlink(missing_ok=True)
    progress = files.scratch_file(log.parent, f"{log.stem}.progress")
    os.environ.update({"SARL_PROGRESS_FILE": str(progress.resolve()), "TQDM_DISABLE": "1"})
    try:
        values = params.load_yaml(args.params)
        if os.environ.get(runlog.LOG_ENV):  # one more timing of the run's floor (sarl_lib.runs.runlog)
            floor.sample_log()
        paths.ensure(output.parent)
    except BaseException:
        progress.unlink(missing_ok=True)
        raise
    console.line(f"[{k}/{n}] {name}: started")
    start, stop = time.monotonic(), threading.Event()
    watcher = threading.Thread(target=_watch, args=(console, progress, stop), daemon=True)
    watcher.start()
    code, outcome, partial = 1, "", []
    try:
        for attempt in (1, 2):
            try:  # papermill writes into a temporary file that becomes ``output`` only on success
                files.atomic_write(output, lambda tmp: _execute(args, values, tmp, partial), suffix=".ipynb")
            except Exception as exc:  # noqa: BLE001 -- reported, and the run counts as failed
                clash = attempt == 1 and "Address already in use" in log.read_text(errors="replace")
                if clash:
                    _note(f"ZMQ port clash, retrying once ({exc!r})")
                    partial.clear()
                    continue
                outcome = f"FAILED ({type(exc).__name__}: {_first_line(exc)})"
                _note(f"notebook failed: {type(exc).__name__}\n{exc}")  # the traceback, in the log
                _note(f"the failed run: {_keep_failed(partial, failed)}")  # never a target
                break
            code = 0
            break
    except KeyboardInterrupt:
        code, outcome = 130, "interrupted"
    finally:
        stop.set()
        watcher.join(timeout=2)
        console.clear()
        done, total = read_progress(progress)
        progress.unlink(missing_ok=True)
    seconds = time.monotonic() - start
    if code == 0:
        what = f"{total} trials" if total else "done"
        console.line(f"[{k}/{n}] {name}: {what}, {seconds:.0f} s")
    else:
        console.line(f"[{k}/{n}] {name}: {outcome} after {seconds:.0f} s; log: {paths.relative(log)}")
    return code


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    lines = [l for l in text.splitlines() if l.strip() and not set(l.strip()) <= set("-")]
    errors = [l for l in lines if "Error" in l or "Exception" in l]
    return (errors[-1] if errors else lines[-1] if lines else "")[:200]


def verdict_counts(report: Path) -> dict[str, int]:
    """Counts of the ``verdict`` column of ``report/tables/ch7-conclusions.csv`` (empty if absent)."""
    table = report / "tables" / "ch7-conclusions.csv"
    if not table.is_file():
        return {}
    counts: dict[str, int] = {}
    with table.open(newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            verdict = (row.get("verdict") or "").strip()
            if verdict:
                counts[verdict] = counts.get(verdict, 0) + 1
    return counts


def summary(args: argparse.Namespace) -> int:
    report = Path(args.report)
    counts = verdict_counts(report)
    tally = ", ".join(f"{v} {k}" for k, v in counts.items())
    note = "" if args.profile == "full" else f"; profile {args.profile!r}: not the thesis's settings"
    print(
        f"open {paths.relative(report / 'index.html')}"
        + (f" -- conclusions: {tally}" if tally else "")
        + note
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sarl_lib.runs.execute")
    sub = parser.add_subparsers(dest="cmd", required=True)
    one = sub.add_parser("run", help="execute one notebook into place, or leave nothing")
    one.add_argument("--stem", required=True)
    one.add_argument("--notebook", required=True)
    one.add_argument("--params", required=True)
    one.add_argument("--output", required=True)
    one.add_argument("--log", required=True)
    one.add_argument("--cwd", default=str(paths.ROOT))
    one.add_argument("--execution-timeout", type=int, default=21600)
    one.add_argument("--start-timeout", type=int, default=120)
    last = sub.add_parser("summary", help="the last line of make reproduce")
    last.add_argument("--report", default=str(paths.report_dir()))
    last.add_argument("--profile", default="full")
    args = parser.parse_args(argv)
    if args.cmd != "run":
        return summary(args)
    try:
        return run(args)
    finally:
        _close_log()


if __name__ == "__main__":
    sys.exit(main())
