"""``facewb encode|decode|fap-info`` on the FBA stream: in process (typer's runner), and the
error path as a user sees it (subprocess: one line on stderr, exit code 2)."""

from __future__ import annotations

import json

import numpy as np
from test_cli import assert_clean_error, facewb
from test_coding_stream import synthetic
from typer.testing import CliRunner

from workbench.animation.fapfile import read_fap, write_fap
from workbench.cli import app
from workbench.coding import tables


class Result:
    def __init__(self, res) -> None:
        self.returncode = res.exit_code
        self.stdout = res.stdout
        self.stderr = ""


def run(*args: str) -> Result:
    return Result(CliRunner().invoke(app, list(args), catch_exceptions=False))


def test_encode_decode_info(tmp_path):
    src = write_fap(tmp_path / "in.fap", synthetic().header, synthetic().frames)
    fba = tmp_path / "out.fba"
    res = run("encode", str(src), "-o", str(fba), "--quant", "0", "--intra-every", "20",
                 "--json")
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    for key in ("kbit_s", "bits_per_frame", "n_frames", "fps", "max_error_fapu",
                "rms_error_fapu"):
        assert key in rep
    assert rep["n_frames"] == 60 and rep["fps"] == 25 and rep["max_error_fapu"] == 0
    assert rep["kbit_s"] == 8 * fba.stat().st_size * 25 / 60 / 1000
    back = tmp_path / "back.fap"
    res = run("decode", str(fba), "-o", str(back), "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["n_frames"] == 60
    assert list(read_fap(back).frames) == list(read_fap(src).frames)
    res = run("fap-info", str(fba), "--json")
    info = json.loads(res.stdout)
    assert info["n_frames"] == 60 and info["fps"] == 25 and info["version"] == "fba"
    assert info["masked"] == sorted({int(k) for f in read_fap(src).frames for k in f.masked})


def test_damaged_stream_errors_and_resync(tmp_path):
    src = write_fap(tmp_path / "in.fap", synthetic().header, synthetic().frames)
    fba = tmp_path / "out.fba"
    assert run("encode", str(src), "-o", str(fba), "--intra-every", "10").returncode == 0
    data = fba.read_bytes()
    cut = tmp_path / "cut.fba"
    cut.write_bytes(data[: len(data) // 2])
    assert_clean_error(facewb("decode", str(cut), "-o", str(tmp_path / "x.fap")),
                       "cut.fba: byte ", ", frame ")
    assert not (tmp_path / "x.fap").exists()
    res = run("decode", str(cut), "-o", str(tmp_path / "x.fap"), "--resync", "--json")
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    assert rep["losses"] and 0 < rep["n_frames"] < 60
    decoded = read_fap(tmp_path / "x.fap")
    steps = tables.quant_steps()  # fap_quant 1 by default
    assert (np.abs(decoded.frames[0].values - read_fap(src).frames[0].values) <= steps / 2).all()


def test_stream_send_receive(tmp_path):
    import socket
    import subprocess
    import sys
    import time

    src = write_fap(tmp_path / "in.fap", synthetic().header, synthetic().frames)
    with socket.socket() as s:  # a free loopback port
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "rec.fap"
    rx = subprocess.Popen([sys.executable, "-m", "workbench.cli", "stream", "receive",
                           "--port", str(port), "-o", str(out), "--frames", "60",
                           "--timeout", "120"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True)
    try:
        deadline = time.monotonic() + 120
        while True:  # wait until it listens
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert rx.poll() is None and time.monotonic() < deadline, rx.stderr.read()
            time.sleep(0.2)
        res = run("stream", "send", str(src), "--to", f"ws://127.0.0.1:{port}/", "--speed",
                  "20", "--json")
        assert res.returncode == 0
        assert json.loads(res.stdout)["frames"] == 60
        assert rx.wait(timeout=120) == 0, rx.stderr.read()
    finally:
        if rx.poll() is None:
            rx.kill()
    got = read_fap(out).frames
    assert [f.number for f in got] == [f.number for f in read_fap(src).frames]
