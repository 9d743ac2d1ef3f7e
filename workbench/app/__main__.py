"""``python -m workbench.app [MODEL] [--port N] [--host H] [--fap F] [--workdir D] ...``:
run the web workbench (the options of ``facewb serve``)."""

from __future__ import annotations

import argparse

from workbench.app.server import serve
from workbench.errors import WorkbenchError


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m workbench.app", description=__doc__)
    parser.add_argument("model", nargs="?", default=None,
                        help="mesh path or embedded dataset name")
    parser.add_argument("--port", type=int, default=8080)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--fap", default=None, help=".fap file shown on the timeline")
    parser.add_argument("--workdir", default=None, help="work folder (default: current)")
    parser.add_argument("--token", default=None, help="token (default: a random one)")
    parser.add_argument("--no-token", action="store_true", help="no token (loopback only)")
    parser.add_argument("--log", default=None, help="log file")
    args = parser.parse_args(argv)
    try:
        serve(args.model, args.port, args.host, fap=args.fap, workdir=args.workdir,
              token=args.token, no_token=args.no_token, log=args.log)
    except WorkbenchError as exc:
        parser.exit(2, f"error: {exc}\n")


if __name__ == "__main__":
    main()
