"""The fast test set stays fast: a test that needs a whole ``make reproduce`` must be marked slow.

``conftest.pytest_collection_modifyitems`` refuses any collection where a test uses a fixture of
``conftest.REPRODUCE_FIXTURES`` without the ``slow`` marker, so every run of the real suite checks its own
markers; this checks that the refusal happens, on a scratch test file.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import REPRODUCE_FIXTURES

TESTS = Path(__file__).resolve().parent


def _collect(*args: str, cwd: Path = TESTS.parent) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_an_unmarked_test_that_needs_a_reproduce_is_refused(tmp_path):
    (tmp_path / "conftest.py").write_text((TESTS / "conftest.py").read_text())
    fixture = sorted(REPRODUCE_FIXTURES)[0]
    (tmp_path / "test_scratch.py").write_text(
        f"import pytest\n\ndef test_unmarked({fixture}):\n    pass\n\n"
        f"@pytest.mark.slow\ndef test_marked({fixture}):\n    pass\n"
    )
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    slow: slow\n    browser: browser\n")
    done = _collect(str(tmp_path), cwd=tmp_path)
    assert done.returncode != 0
    assert "test_unmarked" in done.stdout + done.stderr
    assert "test_marked" not in (done.stdout + done.stderr).split("marked slow:")[-1]
