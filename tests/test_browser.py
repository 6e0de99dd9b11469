"""The rating notebook in a real browser: JupyterLab on loopback, Debian's chromium driven by Playwright.

JupyterLab is started by ``make lab`` (on a free port, with a token, serving a temporary folder) and shown
at 1366 x 768. With the keyboard only, types what is no rating (``nan``, ``11``, ``7.25``: refused with the
reason, nothing logged), rates five segment queries (digits + Enter, and the key for "0: no objective"),
each typed the moment the rating field is back, one of them with "4" and Enter typed straight after its
Enter (while the learner works: the field keeps the focus, and the window says those keys were not used),
undoes one, kills the kernel (a crash), lets
JupyterLab restart it, runs the notebook again and checks -- on the log file, not on pixels -- the log and
the query shown, and that the window fits the screen. Saves screenshots of a segment query
(``report/figures/rating-window-segment.png``) and of a variance-protocol query
(``report/figures/rating-window-variance.png``).

A mixed session (ratings and comparisons, EPD picking the kind), keyboard only: the initial demonstrations
rated, a comparison answered with ``→`` (B), undone with ``u``, the page reloaded in the middle (the kernel
lives on; the notebook is run again and resumes the session), the comparison answered with ``←`` (A), a
rating, an "about equal" (``=``); then its log replayed headless to the same final policy, its seconds per
query written as a table (``report/logs/rating-browser-seconds.md``), and screenshots of the pair view
(``report/figures/rating-pair-view.png``) and of the why-this-query panel
(``report/figures/rating-why-panel.png``).

Latency, measured in the browser: from the keydown of each rating's Enter to the next query's plot shown
(its new image decoded), for the initial demonstrations; written with the machine's load to
``report/logs/rating-browser.json`` (:data:`LATENCY_LOG`), which ``make bench`` reads
(``rating_keydown_to_plot_ms_initial``). Not asserted: speed is a benchmark, not a test.

Only Debian's ``/usr/bin/chromium`` is used (never a browser download); ``.ci/run`` installs it.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import signal
import socket
import statistics
import subprocess
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from sarl_lib import files, paths
from sarl_lib.learner import Learner
from sarl_lib.rating import field, sessions

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
NOTEBOOK = paths.NOTEBOOKS / "rating.ipynb"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: What is typed for the five queries (segments 1-4 of rollout 0, segment 1 of rollout 1): "z" rates 0.
KEYS = ("1.5", "7", "z", "z", "2.5")
TYPED = (1.5, 7.0, 0.0, 0.0, 2.5)
#: Typed into the first query's field, then Enter: no rating, refused with this reason, nothing logged.
REFUSED = {"nan": "'nan' is not a rating", "11": "11 is outside 0\u201310", "7.25": "one decimal: 7.25"}
#: The query (0-based) whose Enter is followed at once by "4" and Enter, typed while the learner works.
EARLY_AFTER = 1
#: Where the browser-measured latency goes (make bench: benchmarks/bench_rating_browser.py).
LATENCY_LOG = Path("logs") / "rating-browser.json"
VIEWPORT = {"width": 1366, "height": 768}
#: The rating window of the notebook on display (a notebook restored in a hidden tab has one too).
SHOWN_WINDOW = ".jp-NotebookPanel:not(.lm-mod-hidden) .sarl-window"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_server(url: str, token: str, proc: subprocess.Popen, log: Path, limit: float = 90.0) -> None:
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"JupyterLab exited with {proc.returncode}:\n{log.read_text()[-3000:]}")
        try:
            req = urllib.request.Request(f"{url}/api/status", headers={"Authorization": f"token {token}"})
            with urllib.request.urlopen(req, timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.25)
    pytest.fail(f"JupyterLab did not answer within {limit:.0f} s:\n{log.read_text()[-3000:]}")


def _kernel_pids(url: str, token: str) -> list[int]:
    """PIDs of the server's kernels (found by their connection file, named after the kernel id)."""
    req = urllib.request.Request(f"{url}/api/kernels", headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(req, timeout=5) as r:
        ids = [k["id"] for k in json.load(r)]
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmd = (proc / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if "ipykernel" in cmd and any(f"kernel-{i}.json" in cmd for i in ids):
            pids.append(int(proc.name))
    return pids


@contextlib.contextmanager
def _make_lab(root: Path, notebook: str):
    """``make lab`` serving ``root`` (isolated, empty Jupyter user settings), opening ``notebook``; yields
    (url, token).

    ``-o .venv/.installed``: the test never rebuilds the environment (``make test`` has just checked it).
    """
    port, token = _free_port(), secrets.token_hex(16)  # empty user settings: make lab's overrides must hold
    env = dict(
        os.environ,
        JUPYTER_TOKEN=token,
        LAB_PORT=str(port),
        JUPYTERLAB_SETTINGS_DIR=str(root / ".lab-settings"),
        JUPYTERLAB_WORKSPACES_DIR=str(root / ".lab-workspaces"),
        JUPYTER_CONFIG_DIR=str(root / ".jupyter"),
        JUPYTER_RUNTIME_DIR=str(root / ".runtime"),
    )
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    cmd = [
        "make",
        "-s",
        "-C",
        str(paths.ROOT),
        "-o",
        ".venv/.installed",
        "lab",
        f"LAB_ROOT={root}",
        f"LAB_NOTEBOOK={notebook}",
        "LAB_ARGS=--LabApp.expose_app_in_browser=True",
    ]
    log = root / "jupyterlab.log"
    with log.open("w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        _wait_for_server(url, token, proc, log)
        assert f"make lab: open {url}/lab/tree/{notebook}?token={token}" in log.read_text()
        yield url, token
    finally:
        os.killpg(proc.pid, signal.SIGTERM)  # make and the server it runs; the server shuts its kernels down
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _run_all(page, file: str) -> None:
    """Run every cell of notebook ``file`` once its kernel is ready: its own panel, made the current one (the
    workspace may restore another notebook beside it, and the current widget can change while it loads).
    Fails, naming what it waited for, after two minutes."""
    page.evaluate(
        """async (file) => {
        const app = window.jupyterapp;
        const deadline = Date.now() + 120000;
        const wait = async (what, ok) => {
            while (!ok()) {
                if (Date.now() > deadline) { throw new Error(`${file}: waited 120 s for ${what}`); }
                await new Promise(r => setTimeout(r, 100));
            }
        };
        const find = () => [...app.shell.widgets('main')].find(w => w.context && w.context.path === file);
        await wait('its notebook panel', () => find() !== undefined);
        const panel = find();
        await panel.context.ready;
        await panel.sessionContext.ready;
        await wait('an idle kernel', () => panel.sessionContext.session?.kernel?.status === 'idle');
        app.shell.activateById(panel.id);
        await wait('its panel to be the current one', () => app.shell.currentWidget === panel);
        await app.commands.execute('notebook:run-all-cells');
    }""",
        file,
    )


def _prepare(tmp_path, name: str, protocol: str, file: str, **extra) -> None:
    """The rating notebook with this test's parameters (a short session; ``extra`` notebook parameters)
    injected, not executed."""
    import papermill

    papermill.execute_notebook(
        str(NOTEBOOK),
        str(tmp_path / file),
        prepare_only=True,
        kernel_name="python3",
        progress_bar=False,
        parameters={
            "session": name,
            "protocol": protocol,
            "n_updates": 1,
            "ratings_dir": str(tmp_path / "ratings"),
            **extra,
        },
    )


def _open(context, url: str, token: str, file: str):
    page = context.new_page()
    page.set_default_timeout(120_000)
    page.goto(f"{url}/lab/tree/{file}?token={token}")
    page.wait_for_function(
        "window.jupyterapp && window.jupyterapp.shell.currentWidget "
        "&& window.jupyterapp.shell.currentWidget.sessionContext"
    )
    page.evaluate("""() => { const app = window.jupyterapp;  // room for the window: the side bar collapsed
        if (!app.shell.leftCollapsed) { app.commands.execute('application:toggle-left-area'); } }""")
    _run_all(page, file)
    window = page.locator(SHOWN_WINDOW).last
    window.locator(".sarl-plot img").wait_for()
    window.scroll_into_view_if_needed()
    window.evaluate("el => el.scrollIntoView({block: 'start'})")
    return page, window


def _launch(pw, tmp_path):
    return pw.chromium.launch_persistent_context(
        str(tmp_path / "chromium-profile"),
        executable_path=str(CHROMIUM),
        headless=True,
        args=CHROMIUM_ARGS,
        viewport=VIEWPORT,
    )


def _type(page, window, keys: str, enter: bool) -> None:
    """Type into the rating field (clicked once, as a person would), Enter if asked."""
    field = window.locator(".sarl-keys textarea")
    field.click()
    page.keyboard.type(keys)
    if enter:
        page.keyboard.press("Enter")


def test_keyboard_only_rating_undo_kill_and_resume(tmp_path):
    if not CHROMIUM.exists():
        pytest.skip(
            f"Debian's chromium is not installed at {CHROMIUM} (apt-get install chromium; .ci/run does)"
        )
    # late: playwright drives a browser; only this test (marked browser) needs it
    from playwright.sync_api import expect, sync_playwright

    # Waits, not measurements (the latencies are make bench lines): a loaded machine may take seconds per
    # query.
    expect.set_options(timeout=60_000)
    name = "browser-test"
    _prepare(tmp_path, name, "viapoint_multi", "rating.ipynb")
    _prepare(tmp_path, "browser-variance", "advancedx_var_single", "variance.ipynb")
    log_path = sessions.session_path(name, tmp_path / "ratings" / "drafts")
    figures = paths.ensure(paths.figures_dir())

    with _make_lab(tmp_path, "rating.ipynb") as (url, token), sync_playwright() as pw:
        context = _launch(pw, tmp_path)
        try:
            page, window = _open(context, url, token, "rating.ipynb")
            latencies = _rate_five_and_undo_one(expect, page, window, log_path)
            shown = _crash_and_resume(expect, page, url, token, name, figures)
            page.close()

            page, window = _open(context, url, token, "variance.ipynb")
            expect(window.locator(".sarl-counters")).to_contain_text("Query 1 (index 0)")
            window.screenshot(path=str(figures / "rating-window-variance.png"))
            assert page.locator(".Toastify__toast").count() == 0  # make lab turned the news toast off
        finally:
            context.close()

    contents = sessions.read_session(log_path)
    assert [e.rating for e in contents.effective] == list(TYPED[:4])
    assert [e.event for e in contents.events] == ["rate"] * 5 + [
        "undo"
    ]  # the crash and the resume wrote nothing
    for shot in ("rating-window-segment.png", "rating-window-variance.png"):
        assert (figures / shot).stat().st_size > 10_000
    _check_headless_replay(log_path, contents, shown)
    _log_latency(latencies)


#: Every keydown (time, key, whether the rating field had it) and every query plot shown (time its image was
#: decoded), in the page's own clock.
_WATCH = """(selector) => {
    const seen = {down: [], shown: []};
    window.sarlSeen = seen;
    document.addEventListener('keydown', (e) => seen.down.push(
        {t: performance.now(), key: e.key, field: !!(e.target.closest && e.target.closest('.sarl-keys'))}
    ), true);
    const plot = [...document.querySelectorAll(selector + ' .sarl-plot')].pop();
    let last = (plot.querySelector('img') || {}).src;
    new MutationObserver(() => {  // a new image element, or the same one given a new src
        const img = plot.querySelector('img');
        if (img && img.src !== last) {
            last = img.src;
            img.decode().then(() => seen.shown.push(performance.now()), () => {});
        }
    }).observe(plot, {subtree: true, childList: true, attributes: true, attributeFilter: ['src']});
}"""


def _rate_five_and_undo_one(expect, page, window, log_path) -> list[float]:
    """Refuse what is no rating; rate the five segment queries by keyboard, each the moment the field is back,
    one followed at once by keys typed while the learner works; then undo one.

    Returns the keydown -> next plot shown latencies (ms) of the five ratings (initial demonstrations).
    """
    counters, message = window.locator(".sarl-counters"), window.locator(".sarl-message")
    expect(counters).to_contain_text("Query 1 (index 0)")
    assert window.locator("button.sarl-rate").is_disabled()  # nothing preset
    for typed, reason in REFUSED.items():  # every keystroke reaches the kernel: none acts; Enter refuses
        _type(page, window, typed, enter=True)
        expect(message).to_contain_text(f"Refused: {reason}")
        expect(window.locator(".sarl-keys textarea")).to_have_value("")
    assert sessions.read_session(log_path).events == ()
    page.evaluate(_WATCH, SHOWN_WINDOW)
    acting = []
    for i, keys in enumerate(KEYS):  # typed the moment the field is back (the click waits for it)
        before = page.evaluate("window.sarlSeen.down.length")
        _type(page, window, keys, enter=keys != "z")
        acting.append(before + len(keys) - (keys == "z"))  # the Enter (or the key) that rates
        if i == EARLY_AFTER:  # "4" and Enter at once: typed while the learner works on the rating
            page.keyboard.type("4")
            page.keyboard.press("Enter")
        expect(counters).to_contain_text(f"Query {i + 2} (index {i + 1})")
        if i == EARLY_AFTER:  # the last of the early keys' updates holds the Enter
            expect(message).to_contain_text(f"\u23ce' was {field.TYPED_EARLY}")
            expect(window.locator(".sarl-keys textarea")).to_have_value("")
            page.wait_for_timeout(500)  # settle: no update of the early keys still on its way
        else:
            expect(message).to_contain_text(f"Saved: query {i + 1} rated")
    # the last rating's next plot is decoded asynchronously, after its counters show: wait for it (under
    # load it may come after the message) before reading what the page saw
    page.wait_for_function(
        "(k) => window.sarlSeen.shown.some((t) => t > window.sarlSeen.down[k].t)", arg=acting[-1]
    )
    seen = page.evaluate("window.sarlSeen")
    assert all(d["field"] for d in seen["down"]), seen["down"]  # no key went to the page, busy or not
    _type(page, window, "u", enter=False)
    expect(counters).to_contain_text("Query 5 (index 4)")
    expect(message).to_contain_text("Undone: query 5")
    contents = sessions.read_session(log_path)
    assert [e.event for e in contents.events] == ["rate"] * 5 + ["undo"]  # the early "4" was not logged
    assert [e.rating for e in contents.effective] == list(TYPED[:4])
    shown = seen["shown"]
    return [min(t for t in shown if t > seen["down"][k]["t"]) - seen["down"][k]["t"] for k in acting]


def _log_latency(latencies: list[float]) -> None:
    """Write the browser-measured latencies, with the machine's load, for make bench."""
    files.write_json(
        paths.ensure(paths.report_dir() / LATENCY_LOG.parent) / LATENCY_LOG.name,
        {
            "what": "keydown of a rating's Enter -> the next initial demonstration's plot shown, in chromium",
            "keydown_to_plot_ms_initial": [round(ms, 1) for ms in latencies],
            "median_ms": round(statistics.median(latencies), 1),
            "loadavg_1min": os.getloadavg()[0],
            "cpus": os.cpu_count(),
            "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        },
    )


def _crash_and_resume(expect, page, url, token, name, figures) -> str:
    """Kill the kernel, let JupyterLab restart it, run the notebook again; the resumed window's text.

    The ratings are already on disk: the resumed window shows query 5 again, fits one screen, and is saved
    as ``rating-window-segment.png``.
    """
    pids = _kernel_pids(url, token)
    assert len(pids) == 1
    os.kill(pids[0], signal.SIGKILL)
    dialog = page.locator(".jp-Dialog")
    dialog.wait_for()
    dialog.locator("button.jp-mod-accept").click()
    page.wait_for_function(
        "window.jupyterapp.shell.currentWidget.sessionContext.session?.kernel?.status === 'idle'"
    )
    assert _kernel_pids(url, token) not in ([], pids)  # a new kernel process
    _run_all(page, "rating.ipynb")
    window = page.locator(SHOWN_WINDOW).last
    expect(window.locator(".sarl-counters")).to_contain_text("Query 5 (index 4)")
    expect(window.locator(".sarl-message")).to_contain_text(f"Resumed session '{name}': 4 rating(s)")
    window.locator(".sarl-plot img").wait_for()
    window.evaluate("el => el.scrollIntoView({block: 'start'})")
    box = window.bounding_box()
    assert box["height"] <= VIEWPORT["height"] - 110, box  # one screen inside JupyterLab's bars
    window.screenshot(path=str(figures / "rating-window-segment.png"))
    return window.inner_text()


def _check_headless_replay(log_path, contents, shown: str) -> None:
    """The ratings typed in the browser replay headless to the learner state the window showed.

    A learner fed the same ratings directly ends bit for bit where the replay does.
    """
    replayed = sessions.replay(sessions.Session.open(log_path, readonly=True))
    pending = replayed.ask()
    assert pending.index == 4
    assert f"Query {pending.index + 1} (index {pending.index})" in shown
    assert f"rollouts used {replayed.n_rollouts}" in shown
    direct = Learner.replay(contents.header.learner_config(), list(TYPED[:4]))
    assert direct.events == replayed.events and np.array_equal(direct.ask().traj, pending.traj)


#: The mixed session: viapoint, single GP, seed 0, one policy update, EPD choosing between a rating and a
#: comparison at a fifth of a rating's cost. For the answers below it asks 8 ratings (the initial
#: demonstrations), then a comparison (answered B, undone, answered A after the reload), a rating, a
#: comparison (about equal); then the session is finished.
MIXED = {"seed": 0, "feedback": "mixed", "query_cost": [1.0, 0.2]}
MIXED_RATINGS = ("6.5", "3", "8", "2.5", "5", "7.5", "1", "4")
#: The answers in effect at the end, in order (what the headless replay is fed).
MIXED_ANSWERS = (6.5, 3.0, 8.0, 2.5, 5.0, 7.5, 1.0, 4.0, "a", 6.0, "tie")
SECONDS_TABLE = "rating-browser-seconds"


def _press(page, window, key: str) -> None:
    """Press ``key`` (e.g. ``ArrowLeft``) in the rating field, clicked once first."""
    window.locator(".sarl-keys textarea").click()
    page.keyboard.press(key)


def test_keyboard_only_mixed_session_with_a_reload(tmp_path):
    if not CHROMIUM.exists():
        pytest.skip(
            f"Debian's chromium is not installed at {CHROMIUM} (apt-get install chromium; .ci/run does)"
        )
    from playwright.sync_api import expect, sync_playwright

    expect.set_options(timeout=60_000)
    name, file = "browser-mixed", "mixed.ipynb"
    _prepare(tmp_path, name, "viapoint_single", file, **MIXED)
    drafts = tmp_path / "ratings" / "drafts"
    figures = paths.ensure(paths.figures_dir())

    with _make_lab(tmp_path, file) as (url, token), sync_playwright() as pw:
        context = _launch(pw, tmp_path)
        try:
            page, window = _open(context, url, token, file)
            page.on("dialog", lambda d: d.accept())  # "leave the page?" on the reload: yes
            counters, message = window.locator(".sarl-counters"), window.locator(".sarl-message")
            pair = window.locator(".sarl-pair")
            for i, keys in enumerate(MIXED_RATINGS):  # the initial demonstrations: ratings
                expect(pair).to_be_hidden()
                _type(page, window, keys, enter=True)
                expect(counters).to_contain_text(f"Query {i + 2} (index {i + 1})")
                expect(message).to_contain_text(f"Saved: query {i + 1} rated")
            expect(pair).to_be_visible()  # query 9 compares two rollouts
            expect(window.locator(".sarl-question")).to_contain_text("Which rollout is better")
            _press(page, window, "ArrowRight")
            expect(message).to_contain_text("Saved: query 9, B is better")
            expect(counters).to_contain_text("Query 10 (index 9)")
            _type(page, window, "u", enter=False)
            expect(message).to_contain_text("Undone: query 9 (was answer 'b')")
            expect(counters).to_contain_text("Query 9 (index 8)")

            reloaded = time.monotonic()  # the page reloaded in the middle: the kernel and its log live on
            page.reload()
            page.wait_for_function(
                "window.jupyterapp && window.jupyterapp.shell.currentWidget "
                "&& window.jupyterapp.shell.currentWidget.sessionContext"
            )
            _run_all(page, file)
            window = page.locator(SHOWN_WINDOW).last
            counters, message = window.locator(".sarl-counters"), window.locator(".sarl-message")
            pair = window.locator(".sarl-pair")
            expect(message).to_contain_text(f"Resumed session '{name}': 8 rating(s) replayed")
            expect(counters).to_contain_text("Query 9 (index 8)")
            expect(pair).to_be_visible()
            window.locator(".sarl-plot img").wait_for()
            window.locator(".sarl-why img").wait_for()  # the why-this-query panel: a figure
            window.evaluate("el => el.scrollIntoView({block: 'start'})")
            window.screenshot(path=str(figures / "rating-pair-view.png"))
            window.locator(".sarl-why").screenshot(path=str(figures / "rating-why-panel.png"))
            _press(page, window, "ArrowLeft")
            expect(message).to_contain_text("Saved: query 9, A is better")
            answered = time.monotonic()
            expect(counters).to_contain_text("Query 10 (index 9)")
            expect(pair).to_be_hidden()  # query 10 asks for a rating
            _type(page, window, "6", enter=True)
            expect(message).to_contain_text("Saved: query 10 rated 6.0")
            expect(pair).to_be_visible()  # query 11 compares again
            _type(page, window, "=", enter=False)
            expect(message).to_contain_text("Saved: query 11, about equal")
            expect(window.locator(".sarl-results")).to_contain_text("Session results")
        finally:
            context.close()

    log_path = sessions.session_path(name, drafts)  # one update: not a chapter-6 protocol, kept a draft
    contents = sessions.read_session(log_path)
    assert [e.event for e in contents.events] == ["rate"] * 8 + [
        "compare",
        "undo",
        "compare",
        "rate",
        "compare",
        "done",
    ]
    effective = [e.answer if e.event == "compare" else e.rating for e in contents.effective]
    assert effective == list(MIXED_ANSWERS)
    # the retaken answer's seconds start when the resumed window drew the query, after the reload began:
    # counting from the first drawing (before the reload) would give more than answered - reloaded
    assert 0.0 < contents.effective[8].seconds < answered - reloaded
    for shot in ("rating-pair-view.png", "rating-why-panel.png"):
        assert (figures / shot).stat().st_size > 5_000
    _check_mixed_replay(tmp_path, name, log_path, contents)
    _write_seconds(log_path)


def _check_mixed_replay(tmp_path, name: str, log_path: Path, contents) -> None:
    """The browser session's log replayed headless ends at the final policy the window reported.

    The window wrote its results (``report/sessions/<name>.json``: final rollout at sample 300, learning
    curve, queries) at the end; the headless replay writes the same record, and a learner fed the answers
    directly ends bit for bit where the replay does."""
    from sarl_lib.rating import results

    window_record = json.loads((paths.report_dir() / "sessions" / f"{name}.json").read_text())
    headless = results.save_results(name, sessions.session_results(log_path), folder=tmp_path / "headless")
    replayed = json.loads(headless["json"].read_text())
    for key in ("final_p300", "learning_curve", "queries", "results"):
        assert replayed[key] == window_record[key], key
    direct = Learner.replay(contents.header.learner_config(), list(MIXED_ANSWERS))
    assert direct.events == sessions.replay(sessions.Session.open(log_path, readonly=True)).events


def _write_seconds(log_path: Path) -> None:
    """The browser session's seconds per query, per kind, as a table under ``report/logs`` (timings: out of
    ``report/tables``, which two runs must give byte-identical)."""
    import pandas as pd

    from sarl_lib.rating import compare
    from sarl_lib.report import tables

    rows = compare.session_seconds(log_path).rows()
    assert {r["kind"]: r["n"] for r in rows} == {"rating": 9, "comparison": 2}
    assert all(0.0 < r["q25"] <= r["median"] <= r["q75"] for r in rows)
    df = pd.DataFrame(rows).rename(
        columns={
            "kind": "query kind",
            "n": "answers",
            "median": "median [s]",
            "q25": "q25 [s]",
            "q75": "q75 [s]",
        }
    )
    tables.save_table(
        df,
        SECONDS_TABLE,
        folder=paths.ensure(paths.report_dir() / "logs"),
        caption=(
            "Seconds per query of the browser test's mixed session (keyboard only, in chromium), from the "
            "query fully drawn to the answer, per query kind. Typed by the test at machine speed: the "
            "window's own round trip and the test's waits, not a person's thinking time."
        ),
    )
