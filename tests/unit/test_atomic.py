"""Atomic writes: complete or nothing, with ordinary permissions."""

from __future__ import annotations

import os
import stat

import pytest

from workbench.atomic import atomic_path, atomic_write
from workbench.errors import WorkbenchError


def test_failed_write_keeps_old_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_write(target) as fh:
        fh.write("half")
        raise RuntimeError("boom")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_success_replaces_and_uses_umask_permissions(tmp_path):
    target = tmp_path / "sub" / "out.bin"
    with atomic_write(target, "wb") as fh:
        fh.write(b"new")
    assert target.read_bytes() == b"new"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask


def test_atomic_path_refuses_empty_output(tmp_path):
    target = tmp_path / "pic.png"
    with pytest.raises(OSError, match="nothing was written"), atomic_path(target):
        pass
    assert list(tmp_path.iterdir()) == []
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"png")
    assert target.read_bytes() == b"png"
    assert [p.name for p in tmp_path.iterdir()] == ["pic.png"]


@pytest.mark.parametrize("writer", ["write", "path"])
def test_unwritable_targets_are_named_and_leave_nothing(tmp_path, writer):
    folder = tmp_path / "adir.png"
    folder.mkdir()
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    for target in (folder, blocker / "x.png"):  # a folder; a path under a file
        with pytest.raises(WorkbenchError, match=rf"^{target}: cannot write it"):
            if writer == "write":
                with atomic_write(target) as fh:
                    fh.write("never")
            else:
                with atomic_path(target) as tmp:
                    tmp.write_text("never")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir.png", "afile"]
    assert list(folder.iterdir()) == []
