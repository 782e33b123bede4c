"""SIGKILL of the grader leaves no process behind, and its folders go at the next start.

A grader killed with SIGKILL cannot tidy up.  Its pool processes are told by the
kernel (``PR_SET_PDEATHSIG``: SIGTERM, on which each stops its workers and removes
its run folder), every worker dies with the process that started it (``setpriv
--pdeathsig``), and the folders of the dead run are removed by the next run's
start.  The test can fail: it first sees a worker of the run executing student code
(a sandbox uid), so there is something to outlive the grader.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from conftest import done_bytes, notebook, stub_bytes, write_class, write_files

from grader.engine.sandbox import RUN_PREFIX, processes, remove_stale_run_dirs
from grader.engine.sandbox.rundirs import _pid_alive

REPO = Path(__file__).resolve().parents[2]
SLOW_EMA = (
    "def ema(xs, alpha, x0=0.0):\n"
    "    import time\n"
    "    time.sleep(300)  # far past its time limit: only the grader would stop it\n"
    "    out, m = [], float(x0)\n"
    "    for x in xs:\n"
    "        m = (1 - alpha) * m + alpha * float(x)\n"
    "        out.append(m)\n"
    "    return np.array(out)\n"
)


def _run_folders(pids: set[int]) -> list[Path]:
    return [
        p
        for p in Path(tempfile.gettempdir()).glob(RUN_PREFIX + "*")
        if int(p.name[len(RUN_PREFIX) :].split("-")[0]) in pids
    ]


def _uid(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("Uid:"):
                return int(line.split()[1])
    except OSError:
        pass
    return -1


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigkill_leaves_no_process_and_no_folder_after_the_next_start(tmp_path, jobs):
    nb = notebook("td_learning", {"ema": SLOW_EMA})
    subs = write_class(tmp_path / "subs", {f"s{i}": {"td_learning": nb} for i in range(2)})
    cmd = [sys.executable, "-m", "grader", "grade", str(subs), "--out", str(tmp_path / "out")]
    cmd += ["--only", "td_learning.ema", "--quiet", "--jobs", str(jobs)]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen: set[int] = set()
    first: dict[int, float] = {}
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        below = processes.descendants(proc.pid)
        seen |= set(below)
        now = time.monotonic()
        workers = [p for p in below if _uid(p) >= processes.BASE_UID]
        for p in workers:
            first.setdefault(p, now)
        if any(now - first[p] > 1.5 for p in workers):  # a student's worker, asleep
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before the kill"
    seen |= set(processes.descendants(proc.pid))
    assert any(_uid(p) >= processes.BASE_UID for p in seen)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    # the kernel signals at once; a pool process then tidies up (0.05 s and 0.4 s measured
    # at --jobs 1 and 2); without that the sleeping worker lives on for 300 s
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and [p for p in seen if _pid_alive(p)]:
        time.sleep(0.05)
    assert not [p for p in seen if _pid_alive(p)], "a process of the killed run lived on"
    remove_stale_run_dirs()  # what the next run does first
    assert not _run_folders(seen | {proc.pid})


def test_a_rerun_that_grades_nothing_leaves_every_output_byte_identical(tmp_path):
    """The second run finds everyone graded (same submissions, same grader): every
    file in OUT stays byte for byte, the gradebook's isolation notes included.  The
    control: a changed submission is graded again and its files change."""

    from grader.commands import main as cli_main

    subs = write_files(
        tmp_path / "subs",
        {
            "smithjohn_LATE_12345_67890_01_bandits.ipynb": done_bytes(),
            "al/01_bandits.ipynb": stub_bytes(),
        },
    )
    out = tmp_path / "out"
    args = [
        "grade",
        str(subs),
        "--out",
        str(out),
        "--quiet",
        "--only",
        "bandits.greedy_probability",
    ]
    assert cli_main([*args, "--deadline", "2026-12-01T23:59+00:00"]) == 0

    def snapshot() -> dict[str, bytes]:
        return {
            str(p.relative_to(out)): p.read_bytes()
            for p in sorted(out.rglob("*"))
            if p.is_file() and ".grader-state" not in p.parts
        }

    first = snapshot()
    assert cli_main(args) == 0
    assert snapshot() == first
    (subs / "al" / "01_bandits.ipynb").write_bytes(done_bytes())
    assert cli_main(args) == 0
    changed = {k for k, v in snapshot().items() if first.get(k) != v}
    assert "gradebook.json" in changed and any(k.startswith("students/al/") for k in changed)


def test_an_interrupted_run_exported_gives_nobody_an_invented_zero(tmp_path):
    """A Canvas class stopped by SIGINT after its first student, then exported with
    the roster: the graded student gets their grade, everyone else keeps the cell
    the LMS had (blank), and the export says so with exit status 1.  The control: the
    same class graded to the end gives the one who handed in nothing a 0."""
    import csv
    import io
    import json

    import nbformat

    from grader.commands import main as cli_main
    from grader.engine import outdir

    slow = nbformat.writes(notebook("td_learning", {"ema": SLOW_EMA.replace("300", "0.3")}))
    subs = tmp_path / "subs"
    subs.mkdir()
    for i in range(3):
        (subs / f"student{i}_{1000 + i}_{50 + i}_04_td_learning.ipynb").write_text(slow)
    roster = tmp_path / "roster.csv"
    roster.write_text(
        "Student,ID,SIS User ID,SIS Login ID,Section,RL kit (7)\n"
        "    Points Possible,,,,,1\n"
        + "".join(f"Student {i},{1000 + i},,,A,\n" for i in range(4))  # 1003: nothing handed in
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "grader", "grade", str(subs), "--out", str(out), "--quiet"]
    proc = subprocess.Popen([*cmd, "--only", "td_learning.ema"], cwd=REPO)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if outdir.saved_grades(out):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before the interrupt"
    os.kill(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=60) == 128 + signal.SIGINT
    book = json.loads((out / "gradebook.json").read_text())
    assert book["grader"]["incomplete"] is True and 1 <= len(book["students"]) < 3
    target = tmp_path / "canvas.csv"
    args = ["export", str(out), "--to", "canvas", "--roster", str(roster), "--out", str(target)]
    assert cli_main(args) == 1
    rows = {r["ID"]: r["RL kit (7)"] for r in csv.DictReader(io.StringIO(target.read_text()))}
    graded = {s["lms_id"]: s["final"] for s in book["students"].values()}
    for lms_id, cell in rows.items():
        if lms_id in graded:
            assert float(cell) == round(graded[lms_id], 2)
        elif lms_id:
            assert cell == "", f"{lms_id} was given {cell!r} by a run that never graded them"
    # the control: finished, the one who handed in nothing gets 0
    assert cli_main([*cmd[3:], "--only", "td_learning.ema"]) == 0
    assert cli_main(args) == 0
    rows = {r["ID"]: r["RL kit (7)"] for r in csv.DictReader(io.StringIO(target.read_text()))}
    assert rows["1003"] == "0" and all(rows[str(1000 + i)] != "" for i in range(3))
