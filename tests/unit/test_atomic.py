"""write_atomic: replaces whole files, leaves no temporary behind, and gives a normal file mode."""

from __future__ import annotations

import os
import stat

import pytest

from easyq_tui.atomic import write_atomic


def _mode(path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_new_file_gets_the_umask_mode_not_mkstemps_0600(tmp_path):
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "a.json", b"{}")
        os.umask(0o027)
        write_atomic(tmp_path / "b.json", b"{}")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "a.json") == 0o644
    assert _mode(tmp_path / "b.json") == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.json"]


def test_replacing_keeps_the_old_files_mode_and_content_is_new(tmp_path):
    path = tmp_path / "s.json"
    path.write_bytes(b"old")
    path.chmod(0o664)
    write_atomic(path, b"new")
    assert path.read_bytes() == b"new"
    assert _mode(path) == 0o664


def test_failed_write_leaves_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "s.json"
    path.write_bytes(b"old")
    with pytest.raises(TypeError):
        write_atomic(path, "not bytes")  # type: ignore[arg-type]
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]
