"""Latency of the rating window in the browser, as the last browser test run measured it.

``tests/test_browser.py`` (headless chromium, JupyterLab by ``make lab``) measures, in the page's own clock,
from the keydown of each rating's Enter to the next query's plot shown (its image decoded) over five initial
demonstrations, and writes them with the machine's 1-minute load average to
``report/logs/rating-browser.json``. This module reads that file; it does not start a browser itself (run
the browser test first: ``.venv/bin/python -m pytest -q tests/test_browser.py``).

* ``rating_keydown_to_plot_ms_initial``: the median latency (target <= 300 ms on the idle machine);
* ``rating_keydown_to_plot_ms_initial_max``: the slowest of the five;
* ``rating_keydown_to_plot_loadavg``: the 1-minute load average when they were measured (2 cores: above 2
  the window shared the machine).
"""

from __future__ import annotations

import json

from sarl_lib import paths

#: The browser test's latency log (tests/test_browser.py, LATENCY_LOG).
LOG = "logs/rating-browser.json"


def run() -> dict:
    path = paths.report_dir() / LOG
    if not path.exists():
        return {
            "rating_keydown_to_plot_ms_initial": f"not measured ({LOG} missing: run tests/test_browser.py)"
        }
    got = json.loads(path.read_text())
    return {
        "rating_keydown_to_plot_ms_initial": float(got["median_ms"]),
        "rating_keydown_to_plot_ms_initial_max": float(max(got["keydown_to_plot_ms_initial"])),
        "rating_keydown_to_plot_loadavg": float(got["loadavg_1min"]),
    }
