"""``python -m workbench.app [MODEL] [--port N] [--host H]``: run the web workbench."""

from __future__ import annotations

import argparse

from workbench.app.server import serve


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m workbench.app", description=__doc__)
    parser.add_argument("model", nargs="?", default=None,
                        help="mesh path or embedded dataset name")
    parser.add_argument("--port", type=int, default=8080)
    parser.add_argument("--host", default="127.0.0.1")
    args = parser.parse_args(argv)
    serve(args.model, args.port, args.host)


if __name__ == "__main__":
    main()
