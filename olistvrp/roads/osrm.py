"""OSRM binaries, graph preparation and a loopback-only server lifecycle.

The binaries come from the `osrm-bindings` wheel (its only build is tagged
cp312-abi3, so it is unpacked into its own folder with pip's `--target`
instead of being installed into the venv). Prepared graphs are cached by the
pbf's sha256, profile and algorithm: preparing the same file twice costs a hash.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import requests
from tqdm import tqdm

from olistvrp.core.io import pid_alive, sha256_file, write_json_atomic
from olistvrp.core.paths import cache_dir
from olistvrp.roads import ALGORITHMS, RoadsError

OSRM_VERSION = "26.10.0"
HOST = "127.0.0.1"  # the server never listens on any other address
DEFAULT_MAX_TABLE_SIZE = 1000


class PrepareError(RoadsError):
    """osrm-extract / partition / customize / contract failed on an input."""


class ServerError(RoadsError):
    """osrm-routed did not start, or a port could not be used."""


class PortInUseError(ServerError):
    pass


# --- binaries -----------------------------------------------------------------


def install_dir(root: Path | None = None) -> Path:
    """`<cache>/osrm/26.10.0`: the wheel's contents (osrm/bin, osrm/share/profiles)."""
    return (root or cache_dir()) / "osrm" / OSRM_VERSION


def bin_dir(root: Path | None = None) -> Path:
    return install_dir(root) / "osrm" / "bin"


def profile_path(profile: str = "car", root: Path | None = None) -> Path:
    path = install_dir(root) / "osrm" / "share" / "profiles" / f"{profile}.lua"
    if not path.exists():
        available = sorted(p.stem for p in path.parent.glob("*.lua")) if path.parent.is_dir() else []
        raise FileNotFoundError(
            f"OSRM profile {profile!r} not found at {path}; "
            f"available: {available or 'none (run `olistvrp osrm install`)'}"
        )
    return path


def binary(name: str, root: Path | None = None) -> Path:
    path = bin_dir(root) / name
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run `olistvrp osrm install` first")
    return path


def binary_version(root: Path | None = None) -> str:
    """What `osrm-routed --version` prints (e.g. 'v26.10.0')."""
    out = subprocess.run([str(binary("osrm-routed", root)), "--version"], capture_output=True, text=True, timeout=30)
    return (out.stdout or out.stderr).strip()


def _pip_command(target: Path) -> list[str]:
    # sys.executable, not a `pip` on PATH: works from a fresh venv whose bin/ is not on PATH.
    return [
        sys.executable,
        "-m",
        "pip",
        "install",
        "--no-deps",
        "--only-binary=:all:",
        "--python-version",
        "3.12",
        "--platform",
        "manylinux_2_28_x86_64",
        "--target",
        str(target),
        f"osrm-bindings=={OSRM_VERSION}",
    ]


def install(root: Path | None = None, quiet: bool = False) -> Path:
    """Put the OSRM binaries into `install_dir(root)`; a no-op when they are there and run.

    Returns the bin folder. Installs into a temporary sibling folder first and
    moves it into place, so a killed install never leaves a half folder.
    """
    target = install_dir(root)
    if (target / "osrm" / "bin" / "osrm-routed").exists():
        _check_version(root)
        return bin_dir(root)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        cmd = _pip_command(tmp)
        result = subprocess.run(cmd, capture_output=True, text=True)
        if result.returncode != 0:
            tail = "\n".join((result.stdout + result.stderr).strip().splitlines()[-15:])
            raise RoadsError(f"installing the OSRM binaries failed (exit {result.returncode}): {' '.join(cmd)}\n{tail}")
        if not quiet:
            print(f"installed osrm-bindings=={OSRM_VERSION} into {target}", file=sys.stderr)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    _check_version(root)
    return bin_dir(root)


def _check_version(root: Path | None) -> None:
    try:
        version = binary_version(root)
    except (OSError, subprocess.SubprocessError) as error:
        raise RoadsError(
            f"the OSRM binaries in {bin_dir(root)} do not run ({error}); delete {install_dir(root)} "
            "and rerun `olistvrp osrm install`"
        ) from None
    if version != f"v{OSRM_VERSION}":
        raise RoadsError(f"{bin_dir(root)}/osrm-routed --version printed {version!r}, expected v{OSRM_VERSION}")


# --- graph preparation --------------------------------------------------------


@dataclass(frozen=True)
class Prepared:
    """A routable graph: `base` is the `.osrm` path osrm-routed loads."""

    base: Path
    algorithm: str
    profile: str
    pbf_sha256: str
    pbf_name: str

    def describe(self) -> dict[str, str]:
        return {
            "osrm_version": OSRM_VERSION,
            "algorithm": self.algorithm,
            "profile": self.profile,
            "pbf": self.pbf_name,
            "pbf_sha256": self.pbf_sha256,
        }


def check_pbf(pbf: Path) -> None:
    """Fail early and clearly on a missing file or one that is not an OSM PBF."""
    if not pbf.exists():
        raise FileNotFoundError(f"OSM file {pbf} does not exist")
    if not pbf.is_file():
        raise FileNotFoundError(f"OSM file {pbf} is not a file")
    with open(pbf, "rb") as handle:
        head = handle.read(64)
    # A PBF starts with a 4-byte header length and a BlobHeader of type "OSMHeader".
    if len(head) < 16 or b"OSMHeader" not in head[4:32]:
        raise PrepareError(
            f"{pbf} is not an OSM PBF file (no OSMHeader block at its start: corrupt, truncated or another format)"
        )


def graphs_dir(cache: Path | None = None) -> Path:
    return (cache or cache_dir()) / "osrm" / "graphs"


def prepare(
    pbf: str | os.PathLike,
    algorithm: str = "mld",
    profile: str = "car",
    cache: Path | None = None,
    root: Path | None = None,
    progress: bool = True,
) -> Prepared:
    """osrm-extract, then partition + customize (MLD) or contract (CH); cached.

    `cache` holds prepared graphs (default the user cache), `root` the binaries.
    """
    pbf = Path(pbf)
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
    check_pbf(pbf)
    profile_lua = profile_path(profile, root)
    sha = sha256_file(pbf)
    folder = graphs_dir(cache) / f"{sha[:20]}-{profile}-{algorithm}"
    done = folder / "prepared.json"
    prepared = Prepared(folder / "graph.osrm", algorithm, profile, sha, pbf.name)
    if done.exists():
        return prepared
    folder.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        # osrm-extract writes its outputs beside its input, named after it.
        (work / "graph.osm.pbf").symlink_to(pbf.resolve())
        steps = [[str(binary("osrm-extract", root)), "-p", str(profile_lua), "-t", "2", "graph.osm.pbf"]]
        if algorithm == "mld":
            steps += [
                [str(binary("osrm-partition", root)), "graph.osrm"],
                [str(binary("osrm-customize", root)), "graph.osrm"],
            ]
        else:
            steps += [[str(binary("osrm-contract", root)), "graph.osrm"]]
        bar = tqdm(steps, desc=f"osrm prepare {pbf.name}", unit="step", file=sys.stderr, disable=not progress)
        for cmd in bar:
            bar.set_postfix_str(Path(cmd[0]).name)
            result = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
            if result.returncode != 0:
                tail = "\n".join((result.stdout + result.stderr).strip().splitlines()[-8:])
                raise PrepareError(
                    f"{Path(cmd[0]).name} failed on {pbf} (exit {result.returncode}); "
                    f"is it a valid OSM extract?\n{tail}"
                )
        bar.close()
        (work / "graph.osm.pbf").unlink()
        write_json_atomic(work / "prepared.json", {**prepared.describe(), "source": str(pbf.resolve())})
        try:
            os.replace(work, folder)
        except OSError:
            if not (folder / "prepared.json").exists():
                raise
            # A concurrent prepare of the same content finished first: its graph is the same.
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    return prepared


# --- server -------------------------------------------------------------------


def port_free(port: int) -> bool:
    """Whether osrm-routed could listen on `port`: like it, allow reuse (TIME_WAIT), fail on a listener."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((HOST, port))
        except OSError as error:
            if error.errno in (errno.EADDRINUSE, errno.EACCES):
                return False
            raise
    return True


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((HOST, 0))
        return sock.getsockname()[1]


class OsrmServer:
    """osrm-routed on 127.0.0.1, started on enter and always stopped on exit.

    >>> with OsrmServer(prepare(pbf)) as server:
    ...     requests.get(server.url + "/nearest/v1/driving/-46.63,-23.55")

    `port=None` picks a free port; a given port that is taken raises
    PortInUseError. The process is also stopped at interpreter exit, in case
    the context is never left (e.g. a SIGTERM turned into SystemExit).
    """

    def __init__(
        self,
        prepared: Prepared,
        port: int | None = None,
        max_table_size: int = DEFAULT_MAX_TABLE_SIZE,
        threads: int = 2,
        startup_timeout_s: float = 60.0,
        root: Path | None = None,
    ) -> None:
        self.prepared = prepared
        self.requested_port = port
        self.max_table_size = int(max_table_size)
        self.threads = int(threads)
        self.startup_timeout_s = startup_timeout_s
        self.root = root
        self.port: int | None = None
        self.process: subprocess.Popen | None = None
        self._log: Path | None = None
        self._pid_file: Path | None = None

    @property
    def url(self) -> str:
        if self.port is None:
            raise ServerError("the OSRM server is not running")
        return f"http://{HOST}:{self.port}"

    def __enter__(self) -> OsrmServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        if self.process is not None:
            raise ServerError("this OsrmServer is already running")
        if (
            not Path(str(self.prepared.base) + ".properties").exists()
            and not Path(str(self.prepared.base) + ".fileIndex").exists()
        ):
            raise FileNotFoundError(
                f"no prepared OSRM graph at {self.prepared.base}: run `olistvrp osrm prepare` first"
            )
        if self.requested_port is not None and not port_free(self.requested_port):
            raise PortInUseError(
                f"port {self.requested_port} on {HOST} is already in use; "
                "pick another with --port or leave it out for a free one"
            )
        attempts = 1 if self.requested_port is not None else 3
        for attempt in range(attempts):
            port = self.requested_port if self.requested_port is not None else free_port()
            try:
                self._launch(port)
                return
            except ServerError:
                # A free port can be taken between choosing it and binding it: try another.
                if attempt == attempts - 1 or self.requested_port is not None:
                    raise

    def _launch(self, port: int) -> None:
        stop_orphans(self.prepared.base)
        fd, log = tempfile.mkstemp(prefix="osrm-routed-", suffix=".log")
        self._log = Path(log)
        cmd = [
            str(binary("osrm-routed", self.root)),
            "--ip",
            HOST,
            "--port",
            str(port),
            "--algorithm",
            self.prepared.algorithm.upper(),
            "--max-table-size",
            str(self.max_table_size),
            "--threads",
            str(self.threads),
            "--verbosity",
            "WARNING",
            str(self.prepared.base),
        ]
        with os.fdopen(fd, "w") as handle:
            # Own process group: a Ctrl-C in the terminal reaches Python, which stops it in order.
            self.process = subprocess.Popen(
                cmd, stdout=handle, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True
            )
        self.port = port
        atexit.register(self.stop)
        # Its own session keeps it alive when the owner is SIGKILLed (atexit never runs then):
        # the pid file lets the next start find and stop such an orphan.
        self._pid_file = _pid_file(self.prepared.base, self.process.pid)
        write_json_atomic(
            self._pid_file,
            {
                "pid": self.process.pid,
                "start": _start_ticks(self.process.pid),
                "owner": os.getpid(),
                "owner_start": _start_ticks(os.getpid()),
                "base": str(self.prepared.base),
                "log": str(self._log),
            },
        )
        try:
            self._wait_healthy()
        except BaseException:
            self.stop()
            raise

    def _wait_healthy(self) -> None:
        deadline = time.monotonic() + self.startup_timeout_s
        probe = f"http://{HOST}:{self.port}/nearest/v1/driving/0,0"
        while True:
            if self.process is not None and self.process.poll() is not None:
                raise ServerError(
                    f"osrm-routed exited with status {self.process.returncode} while starting on port {self.port}: "
                    f"{self.log_tail()}"
                )
            try:
                response = requests.get(probe, timeout=2)
                if "code" in response.json():  # any OSRM answer, even an error code, means it serves
                    return
            except (requests.RequestException, ValueError):
                pass
            if time.monotonic() > deadline:
                raise ServerError(
                    f"osrm-routed did not answer on port {self.port} within {self.startup_timeout_s:.0f} s: "
                    f"{self.log_tail()}"
                )
            time.sleep(0.05)

    def log_tail(self, lines: int = 6) -> str:
        if self._log is None or not self._log.exists():
            return "(no log)"
        text = self._log.read_text(errors="replace").strip().splitlines()
        return " | ".join(text[-lines:]) or "(empty log)"

    @property
    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def stop(self) -> None:
        """Stop the process this object started (SIGTERM, then SIGKILL after 5 s)."""
        process, self.process = self.process, None
        if process is not None:
            if process.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    process.send_signal(signal.SIGTERM)
                try:
                    process.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait(timeout=5)
            with contextlib.suppress(Exception):
                atexit.unregister(self.stop)
        pid_file, self._pid_file = self._pid_file, None
        if pid_file is not None:
            pid_file.unlink(missing_ok=True)
        self.port = None
        if self._log is not None:
            self._log.unlink(missing_ok=True)
            self._log = None


# -- orphans -------------------------------------------------------------------------


def _pid_file(base: Path, pid: int) -> Path:
    return base.parent / f".{base.name}.routed-{pid}.json"


def _start_ticks(pid: int) -> int | None:
    """A process's start time (clock ticks since boot): tells a pid from a later process reusing it."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[19])
    except (OSError, IndexError, ValueError):
        return None


def stop_orphans(base: Path) -> list[int]:
    """Stop every osrm-routed on `base` whose owning process is gone (it was SIGKILLed); return their pids.

    Only processes recorded in our pid files, still the same process (start time) and still
    osrm-routed on this graph (command line) are signalled; servers of live owners are left alone."""
    stopped = []
    for record_path in sorted(Path(base).parent.glob(f".{Path(base).name}.routed-*.json")):
        try:
            record = json.loads(record_path.read_text())
            pid, owner = int(record["pid"]), int(record["owner"])
        except (OSError, ValueError, KeyError, TypeError):
            record_path.unlink(missing_ok=True)  # damaged: nothing to act on safely
            continue
        if pid_alive(owner) and _start_ticks(owner) == record.get("owner_start"):
            continue  # its owner still runs it
        if _start_ticks(pid) == record.get("start") and _is_routed_on(pid, str(base)):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
            deadline = time.monotonic() + 5
            while _start_ticks(pid) == record.get("start") and not _is_zombie(pid) and time.monotonic() < deadline:
                time.sleep(0.05)
            if _start_ticks(pid) == record.get("start") and not _is_zombie(pid):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            stopped.append(pid)
            print(
                f"osrm: stopped osrm-routed (pid {pid}) left running by a killed run (owner pid {owner})",
                file=sys.stderr,
            )
        if record.get("log"):
            Path(record["log"]).unlink(missing_ok=True)
        record_path.unlink(missing_ok=True)
    return stopped


def _is_routed_on(pid: int, base: str) -> bool:
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    return bool(argv) and Path(argv[0].decode(errors="replace")).name == "osrm-routed" and base.encode() in argv


def _is_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (OSError, IndexError):
        return True
