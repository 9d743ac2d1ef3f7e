"""``facewb encode|decode|stream``: the MPEG-4 FAP bitstream and live FAP streams."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from workbench.cli.core import JsonOpt, app, fmt, out, print_json
from workbench.errors import WorkbenchError

QuantOpt = Annotated[int, typer.Option(
    "--quant", help="fap_quant 0..31: step = the FAP's quant step x fap_quant (0: exact).")]
IntraOpt = Annotated[int, typer.Option(
    "--intra-every", help="An intra frame at least every N frames (0: only where needed).")]
AutoMaskOpt = Annotated[bool, typer.Option(
    "--auto-mask", help="Drop FAPs the decoder can hold (never move) or mirror (mask type 2).")]
FpsOpt = Annotated[float | None, typer.Option(
    "--fps", help="Frame rate for a .fap file without header.")]


def _read(path: Path):
    from workbench.animation.fapfile import read_fap

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        seq = read_fap(path)
    return seq, [str(w.message) for w in caught]


def _options(quant: int, intra_every: int, auto_mask: bool, fps: float | None):
    from workbench.coding.encode import EncodeOptions

    return EncodeOptions(quant=quant, intra_every=intra_every, auto_mask=auto_mask, fps=fps)


@app.command("encode")
def encode_cmd(
    file: Annotated[Path, typer.Argument(help=".fap file")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The .fba stream to write.")],
    quant: QuantOpt = 1,
    intra_every: IntraOpt = 0,
    auto_mask: AutoMaskOpt = False,
    fps: FpsOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Code a .fap file as an MPEG-4 FBA stream (frame-based predictive coding)."""
    from workbench.atomic import atomic_write
    from workbench.coding.encode import encode
    from workbench.coding.report import coding_report

    seq, warned = _read(file)
    enc = encode(seq, _options(quant, intra_every, auto_mask, fps))
    with atomic_write(output, "wb") as fh:
        fh.write(enc.data)
    rep = coding_report(seq, enc)
    rep = {"input": str(file), "output": str(output), "quant": quant, **rep,
           "warnings": warned}
    if as_json:
        print_json(rep)
        return
    out.print(f"[bold]{output}[/bold]: {rep['n_frames']} frames at {rep['fps']:g} fps, "
              f"{rep['bytes']} bytes, {rep['intra_frames']} intra frames, fap_quant {quant}")
    out.print(f"bit rate {rep['kbit_s']:.3f} kbit/s, {rep['bits_per_frame']:.1f} bits per frame")
    out.print(f"reconstruction error: max {fmt(rep['max_error_fapu'])}, RMS "
              f"{fmt(rep['rms_error_fapu'])} FAPU; lips max {fmt(rep['lip_max_error_fapu'])}, "
              f"RMS {fmt(rep['lip_rms_error_fapu'])}")
    t = Table("group", "name", "FAPs", "max (FAPU)", "RMS (FAPU)",
              title="reconstruction error per FAP group (after the hold rule; AU for angles)")
    for g, s in rep["groups"].items():
        t.add_row(g, s["name"], str(len(s["faps"])), fmt(s["max_error_fapu"]),
                  fmt(s["rms_error_fapu"]))
    out.print(t)


@app.command("decode")
def decode_cmd(
    file: Annotated[Path, typer.Argument(help=".fba stream")],
    output: Annotated[Path, typer.Option("-o", "--output", help="The .fap file to write.")],
    resync: Annotated[bool, typer.Option(
        "--resync", help="On damage, skip to the next start code and report what was lost.")
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Decode an MPEG-4 FBA stream to a .fap file."""
    from workbench.animation.fapfile import write_fap
    from workbench.coding.decode import decode_file

    d = decode_file(file, resync=resync)
    if d.fps is None:
        raise WorkbenchError(f"{file}: the stream announces no frame rate; a .fap file needs one")
    write_fap(output, d.header(), d.frames)
    lost = sum(x.frames_lost or 0 for x in d.losses)
    rep = {"input": str(file), "output": str(output), "name": d.name, "fps": d.fps,
           "n_frames": len(d), "intra_frames": int(d.intra.sum()),
           "frames_lost": lost, "losses": [x.as_dict() for x in d.losses]}
    if as_json:
        print_json(rep)
        return
    out.print(f"[bold]{output}[/bold]: {len(d)} frames at {d.fps:g} fps "
              f"({rep['intra_frames']} intra frames)")
    for x in d.losses:
        where = (f"resumed at byte {x.resumed_offset}, {x.frames_lost} frames lost"
                 if x.resumed_offset is not None else "not resumed")
        out.print(f"[yellow]lost: {x.reason}; {where}[/yellow]", soft_wrap=True)


stream_app = typer.Typer(help="Live FAP streams over WebSocket (send, receive, relay).",
                         no_args_is_help=True)
app.add_typer(stream_app, name="stream")


@stream_app.command("send")
def stream_send(
    file: Annotated[Path, typer.Argument(help=".fap file or .fba stream")],
    to: Annotated[str, typer.Option("--to", help="ws://HOST:PORT/... of a receiver or relay "
                                    "(a relay's sender path is /send).")],
    quant: QuantOpt = 4,
    intra_every: Annotated[int, typer.Option(
        "--intra-every", help="An intra frame at least every N frames (where late receivers "
        "start).")] = 25,
    fps: FpsOpt = None,
    speed: Annotated[float, typer.Option("--speed", help="Play this many times real time.")
                     ] = 1.0,
    as_json: JsonOpt = False,
) -> None:
    """Play a stream in real time (its fps) to a WebSocket receiver: one coded frame per
    message."""
    import asyncio

    from workbench.coding.live import prepare, send_stream

    if not speed > 0:
        raise WorkbenchError(f"--speed must be positive, got {speed}")
    prep = prepare(file, quant=quant, intra_every=intra_every, fps=fps)
    rep = asyncio.run(send_stream(to, prep, realtime=True, speed=speed))
    rep = {"input": str(file), "to": to, "fps": prep.fps, **rep}
    if as_json:
        print_json(rep)
        return
    out.print(f"sent {rep['frames']} frames ({rep['bytes']} bytes) to {to} in "
              f"{rep['seconds']:.2f} s: {rep['kbit_s']:.2f} kbit/s with message headers")


@stream_app.command("receive")
def stream_receive(
    output: Annotated[Path, typer.Option("-o", "--output", help="The .fap file to write.")],
    port: Annotated[int | None, typer.Option("--port", help="Port to listen on.")] = None,
    source: Annotated[str | None, typer.Option(
        "--from", help="Instead of listening, watch ws://HOST:PORT/watch of a relay.")] = None,
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    frames: Annotated[int | None, typer.Option(
        "--frames", help="Stop after this many frames (default: when the sender leaves).")
    ] = None,
    timeout: Annotated[float, typer.Option(
        "--timeout", help="Give up after this many seconds.")] = 3600.0,
    as_json: JsonOpt = False,
) -> None:
    """Record one live stream to a .fap file."""
    import time

    from workbench.coding.live import LiveReceiver, record_to_fap

    if (port is None) == (source is None):
        raise WorkbenchError("give --port (listen) or --from URL (watch a relay)")
    rx = LiveReceiver(host, port or 0, record=True)
    rx.watch(source) if source else rx.start()
    try:
        seen = False
        deadline = time.monotonic() + timeout
        if not as_json:
            out.print(f"receiving on {rx.url}")
        while time.monotonic() < deadline:
            if frames is not None and rx.wait_frames(frames, 0.2):
                break
            if frames is None:
                time.sleep(0.2)
            st = rx.stats()
            seen = seen or st.connected
            if frames is None and seen and not st.connected:
                break
        st = rx.stats()
    finally:
        rx.stop()
    n = record_to_fap(rx, output)
    rep = {"output": str(output), "n_frames": n, **st.as_dict()}
    if as_json:
        print_json(rep)
        return
    lat = "—" if st.latency_ms_mean is None else f"{st.latency_ms_mean:.1f} ms"
    out.print(f"[bold]{output}[/bold]: {n} frames; dropped {st.frames_dropped}; mean latency "
              f"{lat}")


@stream_app.command("relay")
def stream_relay(
    port: Annotated[int, typer.Option("--port", help="Port to listen on (sender: /send, "
                                      "watchers: any other path).")],
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    queue: Annotated[int, typer.Option(
        "--queue", help="Frames buffered per watcher before it drops to the next intra frame.")
    ] = 32,
    seconds: Annotated[float | None, typer.Option(
        "--seconds", help="Stop after this many seconds (default: Ctrl-C).")] = None,
) -> None:
    """Fan one live stream out to several watchers without head-of-line blocking."""
    from workbench.coding.live import Relay, run_forever

    with Relay(host, port, queue_size=queue) as relay:
        out.print(f"relay on ws://{host}:{relay.port}/ (sender: /send)")
        run_forever(relay, until=seconds)
        out.print(f"forwarded {relay.forwarded} messages")
