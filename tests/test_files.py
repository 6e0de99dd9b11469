"""files.atomic_write: bytes, text and a writer callback; nothing half-written, nothing left behind."""

from __future__ import annotations

import errno

import pytest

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
