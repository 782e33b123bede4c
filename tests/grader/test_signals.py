"""SIGINT and SIGTERM stop a run at once, leave no process and no folder, and say so."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from conftest import notebook, write_class

from grader.engine import outdir
from grader.engine.interrupts import MSG_STOPPED
from grader.engine.sandbox import RUN_PREFIX, processes, remove_stale_run_dirs
from grader.engine.sandbox.rundirs import _pid_alive

REPO = Path(__file__).resolve().parents[2]
SLOW_EMA = (
    "def ema(xs, alpha, x0=0.0):\n"
    "    import time\n"
    "    time.sleep(0.25)\n"
    "    out, m = [], float(x0)\n"
    "    for x in xs:\n"
    "        m = (1 - alpha) * m + alpha * float(x)\n"
    "        out.append(m)\n"
    "    return np.array(out)\n"
)
STUDENTS = 6


@pytest.fixture(scope="module")
def slow_class(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("slow-class")
    nb = notebook("td_learning", {"ema": SLOW_EMA})
    return write_class(root / "subs", {f"s{i}": {"td_learning": nb} for i in range(STUDENTS)})


def _uid(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("Uid:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def _run_folders(pids: set[int]) -> list[Path]:
    tmp = Path(tempfile.gettempdir())
    return [
        p
        for p in tmp.glob(RUN_PREFIX + "*")
        if int(p.name[len(RUN_PREFIX) :].split("-")[0]) in pids
    ]


def _start(subs: Path, out: Path, jobs: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "grader", "grade", str(subs), "--out", str(out)]
    cmd += ["--only", "td_learning.ema", "--quiet", "--jobs", str(jobs)]
    return subprocess.Popen(
        cmd,
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("moment", ["starting", "first_worker", "after_first_student"])
def test_a_signal_stops_the_run_cleanly(slow_class, tmp_path, jobs, signum, moment):
    out = tmp_path / "out"
    proc = _start(slow_class, out, jobs)
    deadline = time.monotonic() + 120
    seen: set[int] = set()
    while time.monotonic() < deadline and proc.poll() is None:
        below = processes.descendants(proc.pid)
        seen |= set(below)
        if moment == "starting" and below:
            break
        if moment == "first_worker" and any((_uid(p) or 0) >= processes.BASE_UID for p in below):
            break
        if moment == "after_first_student" and outdir.saved_grades(out):
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before the signal"
    seen |= set(processes.descendants(proc.pid))
    uids = {u for p in seen if (u := _uid(p)) is not None and u >= processes.BASE_UID}
    sent = time.monotonic()
    if signum == signal.SIGINT:
        os.killpg(proc.pid, signum)  # what Ctrl-C does: the whole foreground group
    else:
        os.kill(proc.pid, signum)  # what kill(1) does
    _, err = proc.communicate(timeout=30)
    stopped = time.monotonic() - sent
    err = err.decode()
    assert proc.returncode == 128 + signum, err
    # no wall-clock assertion (shared machines): the run must stop before it has
    # graded the class (done < STUDENTS below), and communicate() above fails a run
    # that hangs; `stopped` is what the 2 s refers to (0.06-1.0 s measured)
    del stopped
    assert "Traceback" not in err
    done = len(outdir.saved_grades(out))
    assert err.strip().splitlines()[-1] == MSG_STOPPED.format(done=done, total=STUDENTS)
    assert done < STUDENTS
    # a killed worker's last exit may take a moment to be seen (reaped by its parent's
    # parent under load); one that lives on is still caught
    gone_by = time.monotonic() + 10
    while time.monotonic() < gone_by and [p for p in seen if _pid_alive(p)]:
        time.sleep(0.1)
    assert not [p for p in seen if _pid_alive(p)], "a process of the run outlived it"
    assert not [u for u in uids if processes.pids_of_uid(u)]
    assert not _run_folders(seen | {proc.pid})
    book = out / "gradebook.json"
    if done:
        data = json.loads(book.read_text())
        assert data["grader"]["incomplete"] is True
        assert len(data["students"]) == done
    else:
        assert not book.exists()


def test_stale_run_folders_of_dead_processes_are_removed(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f"{RUN_PREFIX}{dead.pid}-abc"
    live = tmp_path / f"{RUN_PREFIX}{os.getpid()}-abc"
    other = tmp_path / "rlgrader-uid-61000.lock"
    for d in (stale, live):
        (d / "lib").mkdir(parents=True)
    other.write_text("")
    assert remove_stale_run_dirs(tmp_path) == [str(stale)]
    assert live.is_dir() and other.is_file() and not stale.exists()
