"""`olistvrp osrm install|prepare|serve`: the OSRM binaries, prepared graphs and a loopback server."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from olistvrp.cli import _compat
from olistvrp.roads import ALGORITHMS

EXAMPLES = (
    "olistvrp osrm install",
    "olistvrp osrm prepare --osm sao-paulo-centro --osrm-algorithm mld",
    "olistvrp osrm serve --osm sao-paulo-centro --port 5000",
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("osrm", help="OSRM tooling: install the binaries, prepare a graph, serve it on 127.0.0.1")
    osub = p.add_subparsers(dest="osrm_command", metavar="ACTION", required=True)

    i = osub.add_parser("install", help="put the osrm-bindings binaries into the user cache (no-op when present)")
    i.set_defaults(func=run_install)

    pr = osub.add_parser("prepare", help="extract + partition/customize (mld) or contract (ch); cached by sha256")
    _graph_options(pr, required=True)
    pr.set_defaults(func=run_prepare)

    s = osub.add_parser("serve", help="run osrm-routed on 127.0.0.1 until Ctrl-C, printing its URL")
    _graph_options(s, required=False)
    s.add_argument("--port", type=int, default=None, help="TCP port (default: a free one)")
    s.add_argument("--max-table-size", type=int, default=1000, help="largest Table request accepted (default 1000)")
    s.set_defaults(func=run_serve)


def _graph_options(p: argparse.ArgumentParser, required: bool) -> None:
    osm = p.add_argument(
        "--osm",
        required=required,
        default=None,
        metavar="FILE|NAME",
        help="an .osm.pbf file or a named extract from olistvrp/roads/extracts.json"
        + ("" if required else " (default sao-paulo-centro)"),
    )
    _compat.renamed(p, "--pbf", osm)
    algorithm = p.add_argument("--osrm-algorithm", choices=ALGORITHMS, default="mld", help="OSRM routing algorithm")
    _compat.renamed(p, "--algorithm", algorithm)
    p.add_argument("--profile", default="car", help="an OSRM profile shipped in the wheel")


def _errors(fn):
    def wrapped(args: argparse.Namespace) -> int:
        from olistvrp.cli import CommandError
        from olistvrp.roads import RoadsError

        try:
            return fn(args)
        except RoadsError as error:
            raise CommandError(str(error)) from None

    return wrapped


def _pbf(value: str | None) -> Path:
    from olistvrp.roads import extracts

    if value is None:
        value = "sao-paulo-centro"
    if value.endswith(".pbf") or Path(value).exists():
        return Path(value)
    return extracts.resolve(value)


@_errors
def run_install(args: argparse.Namespace) -> int:
    from olistvrp.roads import osrm

    bin_dir = osrm.install()
    print(f"OSRM {osrm.binary_version()} binaries in {bin_dir}")
    return 0


@_errors
def run_prepare(args: argparse.Namespace) -> int:
    from olistvrp.roads import osrm

    osrm.install(quiet=False)
    start = time.perf_counter()
    prepared = osrm.prepare(_pbf(args.osm), algorithm=args.osrm_algorithm, profile=args.profile)
    print(
        f"prepared {prepared.pbf_name} ({args.osrm_algorithm}, {args.profile}) in "
        f"{time.perf_counter() - start:.2f} s: {prepared.base}"
    )
    return 0


@_errors
def run_serve(args: argparse.Namespace) -> int:
    from olistvrp.cli import CommandError
    from olistvrp.roads import osrm

    osrm.install(quiet=False)
    prepared = osrm.prepare(_pbf(args.osm), algorithm=args.osrm_algorithm, profile=args.profile)
    # SIGTERM (e.g. from a process manager) ends the loop like Ctrl-C, so the server is stopped. SIGINT is
    # set too: a process started in the background by a shell inherits it ignored, and Ctrl-C must still stop it.
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        with osrm.OsrmServer(prepared, port=args.port, max_table_size=args.max_table_size) as server:
            try:
                # Inside the try: a signal that lands while the line is still being written (a client may
                # read it and signal at once) stops the server like any other.
                print(
                    f"serving {prepared.pbf_name} ({args.osrm_algorithm}) at {server.url}  (Ctrl-C stops it)",
                    flush=True,
                )
                while server.running:
                    time.sleep(0.2)
            except KeyboardInterrupt:
                print("stopping osrm-routed", file=sys.stderr)
                return 0
            status = server.process.returncode if server.process is not None else None
        raise CommandError(f"osrm-routed exited by itself (status {status})")
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt
