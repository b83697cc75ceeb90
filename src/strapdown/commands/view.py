"""``strapdown view IN`` and ``strapdown demo``: the viser web viewer.

``view`` shows a CSV, an MCAP or a scenario name; ``demo`` needs no argument and
shows the embedded sled recording (or the ``sled`` scenario when the recording
is not there, e.g. an installed wheel without ``recordings/``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .common import from_scenario, load_input

__all__ = ["register", "demo_input", "run_view", "run_demo"]

DEMO_RECORDING = "sled.mcap"


def demo_input() -> Any:
    """The demo trial: the shipped ``recordings/sled.mcap`` if found and readable, else the sled scenario."""
    from ..resources import find_resource

    try:
        path = find_resource("recordings", DEMO_RECORDING)
    except FileNotFoundError as exc:
        print(f"strapdown: {exc}; showing the sled scenario", file=sys.stderr)
        return from_scenario("sled")
    try:
        return load_input(str(path))
    except Exception as exc:  # noqa: BLE001 - the demo must start on a fresh machine regardless
        print(f"strapdown: {path.name} did not load ({exc}); showing the sled scenario", file=sys.stderr)
        return from_scenario("sled")


def _add_server_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to bind (default 127.0.0.1; 0.0.0.0 exposes the viewer to your network)")
    p.add_argument("--port", type=int, default=8080,
                   help="port to try first; if busy the next free one is used (the printed URL is right)")
    p.add_argument("--export", metavar="FILE.viser", default=None,
                   help="write an offline scene recording instead of serving (see docs: ?playbackPath=)")
    p.add_argument("--export-client", metavar="DIR", default=None,
                   help="with --export: also copy viser's static web client to DIR and put the file in it")
    p.add_argument("--force", action="store_true",
                   help="with --export: overwrite existing files (symlinks are replaced, never followed)")


def register(subparsers: Any) -> None:
    """Add the ``view`` and ``demo`` subcommands."""
    p = subparsers.add_parser("view", help="show a trial in the browser (viser): replay, plots, gimbal lessons",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="CSV or MCAP file, or a scenario name (coning, tumble, sled, ...)")
    _add_server_options(p)
    p.set_defaults(func=run_view)
    d = subparsers.add_parser("demo", help="open the built-in sled demo in the browser (no arguments needed)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_server_options(d)
    d.set_defaults(func=run_demo)


def _run(loaded: Any, args: argparse.Namespace) -> int:
    if args.export:
        from ..viz.viser_export import check_export, export_viser, write_client

        force = getattr(args, "force", False)
        out = check_export(args.export, args.export_client, force=force)
        if args.export_client:
            write_client(args.export_client, force=force)
        export_viser(loaded, out, force=force)
        print(f"strapdown: wrote {out}")
        if args.export_client:
            print(f"  open: python -m http.server -d {args.export_client} 8000 --bind 127.0.0.1  then "
                  f"http://127.0.0.1:8000/?playbackPath=/{out.name}")
        else:
            print("  to watch it: viser-build-client --out-dir site && cp it into site/, serve site/ and open "
                  f"/?playbackPath=/{out.name}")
        return 0
    from ..viz.viser_app import serve

    return serve(loaded, host=args.host, port=args.port)


def _fail(exc: BaseException, what: str) -> int:
    print(f"strapdown: error: {what}: {exc}", file=sys.stderr)
    return 2


def run_view(args: argparse.Namespace) -> int:
    """``strapdown view IN``: load, then serve (or export); exit 2 on bad input."""
    try:
        loaded = load_input(args.input)
    except (ValueError, OSError) as exc:  # InputError is a ValueError
        return _fail(exc, f"cannot load {args.input!r}")
    try:
        return _run(loaded, args)
    except ValueError as exc:  # e.g. the engine rejects the trial's own settings
        return _fail(exc, f"cannot show {args.input!r}")


def run_demo(args: argparse.Namespace) -> int:
    """``strapdown demo``: print the reconstruction summary of the embedded sled trial, then show it."""
    import strapdown as sd

    from .common import summary

    loaded = demo_input()
    gravity = loaded.meta.get("gravity_m_s2", sd.DEFAULT_GRAVITY)
    rec = sd.reconstruct(loaded.trial, loaded.initial, gravity=gravity)
    print(summary(loaded, rec), flush=True)
    return _run(loaded, args)


def main(argv: list[str] | None = None) -> int:
    """Run ``view``/``demo`` without the full CLI (``python -m strapdown.commands.view``)."""
    parser = argparse.ArgumentParser(prog="strapdown")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
