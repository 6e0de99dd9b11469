"""files.atomic_write: bytes, text and a writer callback; nothing half-written, nothing left behind."""

from __future__ import annotations

import errno
import os
import stat
import subprocess
import sys

import pytest
from conftest import fill_disk_under

from sarl_lib import files


def test_bytes_and_text_are_written_as_given(tmp_path):
    out = files.atomic_write(tmp_path / "sub" / "a.bin", b"\x00\x01")
    assert out == tmp_path / "sub" / "a.bin" and out.read_bytes() == b"\x00\x01"
    files.atomic_write(out, "é\n")
    assert out.read_bytes() == "é\n".encode("utf-8")
    assert sorted(p.name for p in out.parent.iterdir()) == ["a.bin"]


def test_a_writer_callback_gets_a_temporary_path_beside_the_target(tmp_path):
    seen = []

    def write(tmp):
        seen.append(tmp)
        assert tmp.parent == tmp_path and tmp.name.endswith(".tmp") and tmp.exists()
        tmp.write_bytes(b"png bytes")

    out = files.atomic_write(tmp_path / "fig.png", write)
    assert out.read_bytes() == b"png bytes" and not seen[0].exists()
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_a_failing_writer_leaves_the_old_file_and_no_temporary_one(tmp_path):
    target = files.atomic_write(tmp_path / "table.csv", "old\n")

    def fail(tmp):
        tmp.write_text("half")
        raise ValueError("the writer broke")

    with pytest.raises(ValueError, match="the writer broke") as info:
        files.atomic_write(target, fail)
    assert any(str(target) in note for note in info.value.__notes__)
    assert target.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["table.csv"]


def test_a_full_disk_is_reported_naming_the_target(tmp_path):
    def full(tmp):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(files.DiskFullError, match=r"disk full while writing .*record\.json"):
        files.atomic_write(tmp_path / "record.json", full)
    assert list(tmp_path.iterdir()) == []


# -- a full disk, found mid-write ----------------------------------------------------------------------------
def test_a_disk_full_mid_write_names_the_target_and_leaves_the_old_file(tmp_path, monkeypatch):
    target = files.atomic_write(tmp_path / "index.html", "old page\n")
    fill_disk_under(monkeypatch, tmp_path, room=1000)
    with pytest.raises(files.DiskFullError, match=r"disk full while writing .*index\.html") as info:
        files.atomic_write(target, "x" * 100_000)
    assert info.value.errno == errno.ENOSPC
    assert target.read_text() == "old page\n" and [p.name for p in tmp_path.iterdir()] == ["index.html"]


# -- modes: the umask's, as open() gives a new file ----------------------------------------------------------
@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_mode_of_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        new = files.atomic_write(tmp_path / "table.csv", "a\n")
        by_writer = files.atomic_write(tmp_path / "fig.png", lambda tmp: tmp.write_bytes(b"png"))
        replaced = tmp_path / "old.json"
        replaced.write_text("{}")
        replaced.chmod(0o600)  # as the writer used to leave every file
        files.atomic_write(replaced, "{}\n")
        scratch = files.scratch_file(tmp_path, "x.progress")
    finally:
        os.umask(old)
    for path in (new, by_writer, replaced, scratch):
        assert stat.S_IMODE(path.stat().st_mode) == mode, f"{path.name}: {oct(path.stat().st_mode)}"


def test_the_umask_is_applied_in_a_fresh_process(tmp_path):
    """The mode comes from the umask of the writing process, whatever the umask of the test process."""
    for umask, mode in ((0o022, 0o644), (0o077, 0o600)):
        out = tmp_path / f"u{umask:o}.txt"
        code = f"from sarl_lib import files; files.atomic_write({str(out)!r}, 'x')"
        subprocess.run(
            [sys.executable, "-c", code], check=True, timeout=60, preexec_fn=lambda u=umask: os.umask(u)
        )
        assert stat.S_IMODE(out.stat().st_mode) == mode


# -- temporary names: unique, recognised, swept --------------------------------------------------------------
def test_temporary_files_have_unique_names_that_are_recognised_and_swept(tmp_path):
    seen = []

    def write(tmp):
        seen.append(tmp)
        if len(seen) == 1:  # a second writer of the same file while the first is at work
            files.atomic_write(tmp_path / "fig.png", write)
        tmp.write_bytes(b"png")

    files.atomic_write(tmp_path / "fig.png", write)
    assert len(set(seen)) == 2 and all(files.is_temporary(t) for t in seen)
    nb = []
    files.atomic_write(
        tmp_path / "ch1.ipynb", lambda tmp: nb.append(tmp) or tmp.write_text("{}"), suffix=".ipynb"
    )
    assert (
        nb[0].name.startswith(".ch1.ipynb.")
        and nb[0].name.endswith(".tmp.ipynb")
        and files.is_temporary(nb[0])
    )
    assert not any(files.is_temporary(n) for n in ("fig.png", ".reproduce.lock", "a.tmp", ".status"))
    left = [files.scratch_file(tmp_path / "logs", "ch1.progress"), tmp_path / ".t.csv.0a1b2c3d.tmp"]
    left[1].write_text("half")
    assert files.remove_temporaries(tmp_path) == sorted(left)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["ch1.ipynb", "fig.png"]
