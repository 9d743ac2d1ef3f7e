"""The web server's temporary folder (screenshots, downloads, uploads, photo calibrations):
one locked ``.facewb-serve.XXXXXXXX`` folder, removed when the server stops, and removed by
the next server's start when a server was killed outright (``workbench.atomic``'s locked
temporaries). Each server here gets its own ``TMPDIR``, so servers of other tests running
at the same time do not count."""

from __future__ import annotations

import pytest
from conftest import start_server

from workbench.app.server import TEMP_NAME


def _folders(tmp):
    return sorted(tmp.glob(f".{TEMP_NAME}.*"))


@pytest.fixture
def tmpdir_env(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    return tmp


def test_the_temporary_folder_goes_with_the_server(tmp_path, tmpdir_env):
    work = tmp_path / "work"
    work.mkdir()
    args = ["generic-a", "--no-token", "--workdir", str(work)]
    env = {"TMPDIR": str(tmpdir_env)}

    first = start_server(args, tmp_path / "first.log", env=env)
    _, proc = next(first)
    (folder,) = _folders(tmpdir_env)
    made = sorted(p.name.rsplit("-", 1)[0] for p in folder.iterdir())
    assert made == ["downloads", "facewb-photocal", "shots"], made
    proc.kill()  # killed outright: no clean-up of its own
    proc.wait()
    first.close()
    assert folder.is_dir()

    second = start_server(args, tmp_path / "second.log", env=env)
    _, proc = next(second)
    (now,) = _folders(tmpdir_env)  # the killed server's folder was removed at this start
    assert now != folder and not folder.exists()
    second.close()  # stopped as usual (SIGTERM)
    assert proc.returncode is not None
    assert _folders(tmpdir_env) == [], (tmp_path / "second.log").read_text()[-2000:]
