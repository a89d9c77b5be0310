"""Processes and signals with real processes: `olistvrp evaluate` stopped by SIGTERM (what `timeout`, systemd
and `Popen.terminate()` send), by Ctrl-C (SIGINT to the whole process group) and by SIGKILL of the driver,
while a worker is in the middle of a job. What was stored is kept, no traceback is printed, and no process of
the run is left 2 s later (the bound of docs/reliability.md)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from olistvrp.evaluation.store import read_results
from olistvrp.formats.native import write_native
from tests.conftest import make_random_instance

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
GONE_WITHIN_S = 2.0

# A solver that answers short budgets at once from its start, and on a long budget says so
# (a marker file) and sleeps: a worker that is certainly mid-job when the signal comes.
PLUGIN = """
import os, time
from pathlib import Path
import olistvrp
from olistvrp.solvers import SolverRun

def sleeper(instance, time_s, initial_solutions=(), seed=0, **options):
    if time_s > 5:
        Path(os.environ["SLEEPER_MARK"]).write_text(str(os.getpid()))
        time.sleep(time_s)
    best = initial_solutions[0] if initial_solutions else None
    return SolverRun(solution=best, reported_cost=None, trace=(), version="sleeper 1")

olistvrp.register_solver("sleeper", sleeper)
"""


def _session(sid: int) -> list[int]:
    """Live (not zombie) processes of session `sid`: the driver and everything it started."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            found.append(int(proc.name))
    return found


def _gone(sid: int, within_s: float = GONE_WITHIN_S) -> list[int]:
    """The processes of session `sid` still alive `within_s` seconds from now (returns as soon as none are)."""
    deadline = time.monotonic() + within_s
    while (left := _session(sid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def _start(tmp_path: Path, budgets: str = "0.1,60") -> tuple[subprocess.Popen, Path, list[str]]:
    plugin = tmp_path / "sleeper_plugin.py"
    plugin.write_text(PLUGIN)
    dataset = write_native(tmp_path / "ds", [make_random_instance(12, seed=0).replace(name="one")])
    out = tmp_path / "results.parquet"
    command = [
        sys.executable, "-m", "olistvrp", "evaluate", "--dataset", str(dataset), "--plugin", str(plugin),
        "--solvers", "sleeper", "--initializers", "nn", "--budgets", budgets, "--workers", "2",
        "--results", str(out), "--no-progress",
    ]  # fmt: skip
    env = {**os.environ, "SLEEPER_MARK": str(tmp_path / "mark")}
    proc = subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=_as_from_a_shell)  # fmt: skip
    return proc, out, command


def _as_from_a_shell() -> None:
    """The signal state a command typed in a terminal starts with. A child inherits its parent's signal
    mask and ignored signals: a test run started in the background by a shell (`pytest &`, nohup) has
    SIGINT ignored, and so would the driver, which then sleeps through the Ctrl-C this test sends."""
    signal.pthread_sigmask(signal.SIG_SETMASK, [])
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)


def _signal_state(pid: int) -> str:
    """The blocked, ignored and caught signal masks of `pid` and of each of its threads, for a failure message."""
    try:
        lines = [
            f"{task.name}: " + " ".join(line for line in (task / "status").read_text().splitlines()
                                        if line.startswith(("SigBlk", "SigIgn", "SigCgt", "State")))
            for task in Path(f"/proc/{pid}/task").iterdir()
        ]  # fmt: skip
    except OSError as error:
        return f"(no /proc state: {error})"
    return "; ".join(lines)


def _wait_mid_job(proc: subprocess.Popen, tmp_path: Path, out: Path) -> int:
    """Until the long run sleeps in its worker and the short run's row is stored; the sleeping worker's pid."""
    deadline = time.monotonic() + 120
    parts = out.with_name(out.name + ".parts")
    while not ((tmp_path / "mark").exists() and list(parts.glob("part-*.parquet"))):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"the grid did not reach its long run: {proc.communicate()[1][-2000:]}")
        time.sleep(0.05)
    return int((tmp_path / "mark").read_text())


def _stopped(proc: subprocess.Popen) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        state = _signal_state(proc.pid)
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        pytest.fail(f"the driver did not stop: {err[-2000:]}\nits threads' signal state: {state}")
    return proc.returncode, err


@pytest.mark.parametrize("to", ["driver", "group"])
def test_sigterm_stops_the_workers_keeps_what_is_stored_and_exits_143(tmp_path, to):
    proc, out, command = _start(tmp_path)
    worker = _wait_mid_job(proc, tmp_path, out)
    if to == "driver":
        proc.terminate()  # the driver alone, as Popen.terminate() and systemd's first signal do
    else:
        os.killpg(proc.pid, signal.SIGTERM)  # every process of the group, as `timeout` does
    code, err = _stopped(proc)
    assert code == 143, err
    assert "terminated" in err and "Traceback" not in err, err
    assert not _gone(proc.pid), f"processes left after SIGTERM (the sleeping worker was {worker})"
    # The short run's row is kept (and no failed row for the run that was stopped); a rerun resumes from it.
    kept, _ = read_results(out.with_name(out.name + ".parts"))
    assert list(kept["budget_s"]) == [0.1] and kept["errors"].tolist() == ["[]"]
    short = [("0.1" if before == "--budgets" else arg) for before, arg in zip(["", *command], command, strict=False)]
    rerun = subprocess.run(short, capture_output=True, text=True, cwd=tmp_path, timeout=300,
                           env={**os.environ, "SLEEPER_MARK": str(tmp_path / "mark2")})  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr
    df, _ = read_results(out)
    assert list(df["budget_s"]) == [0.1] and df["wall_s"].tolist() == kept["wall_s"].tolist()  # not run again


def test_ctrl_c_stops_the_grid_without_a_traceback_from_any_process(tmp_path):
    proc, out, _ = _start(tmp_path)
    _wait_mid_job(proc, tmp_path, out)
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C: every process of the foreground group
    code, err = _stopped(proc)
    assert code == 130, err
    assert "interrupted" in err, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "BrokenPipe" not in err, err
    assert not _gone(proc.pid)


def test_sigkill_of_the_driver_ends_its_workers_even_mid_job(tmp_path):
    proc, out, _ = _start(tmp_path)
    worker = _wait_mid_job(proc, tmp_path, out)
    proc.kill()  # the driver cannot clean up: the workers must notice by themselves
    code, err = _stopped(proc)
    assert code == -signal.SIGKILL
    assert not _gone(proc.pid), f"processes left after SIGKILL of the driver (the sleeping worker was {worker})"
    assert "Traceback" not in err, err
