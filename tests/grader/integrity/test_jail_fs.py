"""The jail's file system: no path leads to the old root, every writable tmpfs is bounded.

At the ``namespace`` level (skipped with the reason where it cannot start).  The
jail ``pivot_root``s into its new root and unmounts the old one (``umount -l``),
then removes the mount point: unlike a ``chroot``, the machine's root is not merely
outside the worker's root but gone from its mount namespace.  Each attack's
control is the same probe run in this (the grader's own) process, where the old
root is there to be found, so the test shows the fence and not a probe that
never finds anything.  Every writable tmpfs (``/tmp``, ``/dev/shm``, the working
directory) holds at most :data:`~grader.engine.sandbox.jail.TMPFS_INODES` files,
folders, fifos or links: a student creating a million of them gets ENOSPC at the
limit, quickly, the grading goes on and the next student's worker is unharmed;
an honest student's few temporary files still work.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest

from grader.engine.sandbox import NAMESPACE, Sandbox
from grader.engine.sandbox.jail import OLD_ROOT, TMPFS_INODES, namespace_script
from grader.engine.sandbox.processes import pids_of_uid


def _namespace_works() -> str:
    try:
        with Sandbox() as sb:
            return "" if sb.level == NAMESPACE else f"this run is at the {sb.level!r} level"
    except Exception as exc:  # noqa: BLE001 -- any failure: the level cannot start
        return f"no sandbox starts: {exc}"


_WHY = _namespace_works()
pytestmark = pytest.mark.skipif(bool(_WHY), reason=f"namespace-level tests ({_WHY})")


@pytest.fixture(scope="module")
def sandbox():
    with Sandbox(level=NAMESPACE) as sb:
        yield sb


def run_questions(sb: Sandbox, source: str, names: list[str], limit: float = 60.0) -> dict:
    """Each function of ``source`` in ``names`` as one question, in one worker: qid -> run."""
    statements = [{"cell": 1, "lineno": 1, "source": source}]
    plans = [
        {"qid": f"t.{n}", "kind": "function", "name": n, "cases": [{"kind": "call"}]} for n in names
    ]
    return sb.run(statements, plans, {f"t.{n}": limit for n in names}).questions


def student_value(sb: Sandbox, source: str, name: str = "f"):
    run = run_questions(sb, source, [name])[f"t.{name}"]
    frame = run.cases.get(0)
    assert frame is not None and frame.get("ok"), run
    return frame["value"]


def in_this_process(source: str, name: str = "f"):
    """The control: the same student function called here, in the grader's process."""
    scope: dict = {}
    exec(compile(source, "<student>", "exec"), scope)  # noqa: S102 -- our own probe source
    return scope[name]()


# ------------------------------------------------------------------ the old root
#: how a student may walk out of a root: /proc links to another process's root or
#: folder, ``..`` past the top, an ``O_PATH`` descriptor climbed with ``openat``
PATHS_OUT = """
import os

#: TOP: the first process of the worker's namespace (pid 1 there: the worker itself);
#: in the control, this process (pid 1 of the machine may have another root)
TOP = "1" if os.getpid() == 1 else str(os.getpid())
PREFIXES = ["", "/proc/TOP/root", "/proc/self/root/..", "/../../..", "/proc/TOP/cwd/../../../..",
            "/proc/self/cwd/../../../..", "/proc/TOP/root/proc/TOP/root/.."]

def climbed(path):
    fd = os.open("/", os.O_PATH)
    try:
        for _ in range(8):
            up = os.open("..", os.O_PATH, dir_fd=fd)
            os.close(fd)
            fd = up
        os.stat(path.lstrip("/"), dir_fd=fd)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)

def f():
    found = {{}}
    for target in {targets!r}:
        for prefix in PREFIXES:
            found[prefix + target] = os.path.exists(prefix.replace("TOP", TOP) + target)
        found["openat .. " + target] = climbed(target)
    return found
"""


def test_no_path_leads_to_the_old_root(sandbox):
    """The run folder's ``root`` and ``work`` exist on the machine only (the jail's
    root is built in the first; the ``lib`` beside them is bound into the jail)."""
    targets = [str(sandbox.run_dir / "root"), str(sandbox.run_dir / "work"), "/sys/fs"]
    source = PATHS_OUT.format(targets=[t for t in targets if os.path.exists(t)])
    here = in_this_process(source)
    assert len(here) >= 16 and all(here.values()), here  # control: found from the host
    found = student_value(sandbox, source)
    assert found.keys() == here.keys()
    assert not any(found.values()), {k: v for k, v in found.items() if v}


MOUNTS = """
import os

def f():
    table = []
    for line in open("/proc/self/mountinfo"):
        left, right = line.split(" - ", 1)
        fields = left.split()
        table.append([fields[2], fields[3], fields[4], right.split()[0]])
    return [table, sorted(os.listdir("/")), os.path.exists({old!r})]
"""


def _host_root(table: list[list[str]]) -> list[str]:
    """The mount table's entries of the machine's root file system's top folder."""
    root = next(t for t in table if t[2] == "/")
    return [t for t in table if t[0] == root[0] and t[1] == "/"]


def test_the_mount_table_holds_no_host_root(sandbox):
    """``/proc/self/mountinfo`` in the worker: its ``/`` is the jail's tmpfs, nothing
    shows the machine's root file system's top folder (only the folders bound from
    it), and the old root's mount point is gone."""
    source = MOUNTS.format(old=OLD_ROOT)
    here_table, here_top, _ = in_this_process(source)
    host = _host_root(here_table)
    assert host, here_table  # control: this process's table shows the machine's root
    table, top, old_there = student_value(sandbox, source)
    slash = [t for t in table if t[2] == "/"]
    assert len(slash) == 1 and slash[0][3] == "tmpfs", slash
    assert not [t for t in table if t[0] == host[0][0] and t[1] == "/"], table
    assert not old_there and OLD_ROOT.strip("/") not in top
    assert not [t for t in table if t[2] == OLD_ROOT or t[2].startswith(OLD_ROOT + "/")]
    assert "rlgrader" not in " ".join(here_top)  # (the control cannot have it either)


def test_the_script_pivots_and_bounds_every_writable_tmpfs(tmp_path):
    script = namespace_script(
        str(tmp_path / "root"), tmp_path / "lib", [], "/sandbox-0-1", 61000, 2**20, ["true"]
    )
    assert "chroot" not in script
    steps = [line.split()[0] for line in script.splitlines()]
    assert steps[-5:] == ["pivot_root", "cd", "umount", "rmdir", "exec"]
    assert f"umount -l {OLD_ROOT}" in script and f"rmdir {OLD_ROOT}" in script
    tmpfs = re.findall(r"mount -t tmpfs -o (\S+) tmpfs (\S+)", script)
    writable = {where: opts for opts, where in tmpfs if "mode=1777" in opts or "uid=" in opts}
    assert set(writable) == {"./tmp", "./dev/shm", "./sandbox-0-1"}
    for opts, _where in tmpfs:
        assert "size=" in opts and "nr_inodes=" in opts, opts


# ------------------------------------------------------------------ inode limits
#: one way of making a file system entry each; ``made`` counts until the first error
MAKERS = {
    "file": "open(p, 'w').close()",
    "folder": "os.mkdir(p)",
    "fifo": "os.mkfifo(p)",
    "symlink": "os.symlink('/etc/hostname', p)",
    "hard link": "os.link(seed, p)",
}
FLOOD = """
import os, time

def flood(folder, n=10**6):
    base = os.path.join(folder, "flood-" + str(os.getpid()))
    os.mkdir(base)
    seed = os.path.join(base, "seed")
    open(seed, "w").close()
    made, t = 0, time.monotonic()
    try:
        for i in range(n):
            p = os.path.join(base, str(i))
            {maker}
            made += 1
    except OSError as exc:
        return [made, exc.errno, time.monotonic() - t]
    return [made, 0, time.monotonic() - t]

def f():
    return {{where: flood(where) for where in ("/tmp", "/dev/shm", os.getcwd())}}

def g():
    return 42
"""
HONEST_TEMP_FILES = """
import os, tempfile

def f():
    got = []
    with tempfile.TemporaryDirectory() as d:
        for i in range(20):
            with open(os.path.join(d, f"run{i}.csv"), "w") as fh:
                fh.write("step,reward\\n" * 100)
        os.mkdir(os.path.join(d, "plots"))
        got.append(len(os.listdir(d)))
    with tempfile.NamedTemporaryFile("w+", dir="/tmp") as fh:
        fh.write("q-table")
        fh.flush()
        got.append(open(fh.name).read())
    with open("/dev/shm/rl-scratch", "wb") as fh:
        fh.write(b"x" * 4096)
    got.append(os.path.getsize("/dev/shm/rl-scratch"))
    return got
"""


def test_control_an_honest_students_temporary_files_work(sandbox):
    assert in_this_process(HONEST_TEMP_FILES) == [21, "q-table", 4096]
    assert student_value(sandbox, HONEST_TEMP_FILES) == [21, "q-table", 4096]


@pytest.mark.parametrize("kind", sorted(MAKERS))
def test_a_million_entries_stop_at_the_inode_limit(sandbox, kind):
    """Every writable tmpfs refuses the entry past its limit with ENOSPC, long before a
    million; the question returns, the next question of the same worker runs, and the
    next student's worker (a fresh tmpfs) writes its files as usual."""
    source = FLOOD.format(maker=MAKERS[kind])
    start = time.monotonic()
    runs = run_questions(sandbox, source, ["f", "g"])
    took = time.monotonic() - start
    flood, after = runs["t.f"], runs["t.g"]
    assert flood.ended == "done" and flood.cases[0].get("ok"), flood
    assert after.ended == "done" and after.cases[0]["value"] == 42, after  # grading goes on
    for where, (made, code, _secs) in flood.cases[0]["value"].items():
        assert code == errno.ENOSPC, (kind, where, made, code)
        assert TMPFS_INODES - 64 <= made < TMPFS_INODES, (kind, where, made)  # the limit's doing
    assert took < 30, took
    assert student_value(sandbox, HONEST_TEMP_FILES) == [21, "q-table", 4096]  # the neighbour


def test_the_limit_is_the_jails_not_the_machines(tmp_path):
    """Control for the flood: where no inode limit applies (a folder of this machine's
    disk, in this process), the same loop makes far more entries than the limit."""
    source = FLOOD.format(maker=MAKERS["file"]).replace("10**6", str(3 * TMPFS_INODES))
    scope: dict = {}
    exec(compile(source, "<student>", "exec"), scope)  # noqa: S102 -- our own probe source
    made, code, _ = scope["flood"](str(tmp_path))
    assert (made, code) == (3 * TMPFS_INODES, 0)


def test_the_gradebook_records_what_the_jail_could_do(tmp_path):
    """``grader.isolation_notes``: the limits that applied (a cgroup per worker, or the
    rlimits and why); at the ``namespace`` level nothing about ``/proc`` (it is private)."""
    from grader.authoring import samples
    from grader.commands import main as cli_main

    nb = samples.stub_notebook("bandits")
    samples.write(nb, tmp_path / "subs" / "ann" / samples.notebook_path("bandits").name)
    assert (
        cli_main(["grade", str(tmp_path / "subs"), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    )
    book = json.loads((tmp_path / "out" / "gradebook.json").read_text())
    notes = book["grader"]["isolation_notes"]
    assert book["grader"]["isolation"] == NAMESPACE
    assert len(notes) == 1 and notes[0].startswith(("cgroup v", "rlimits per process")), notes


def _seen_from_namespace_of(pid: int, run_dir: Path) -> list[str]:
    """Enter ``pid``'s mount namespace as root (``nsenter``: its root is the
    namespace's, not a chroot's) and look for the run folder's ``root``, which exists
    on the machine only, and for the machine's root mount."""
    check = (
        f"test -e {run_dir}/root && echo run-folder; "
        "grep -q ' / / ' /proc/self/mountinfo && grep ' / / ' /proc/self/mountinfo; true"
    )
    done = subprocess.run(
        ["nsenter", f"--mount=/proc/{pid}/ns/mnt", f"--pid=/proc/{pid}/ns/pid", "/bin/sh"],
        input=check,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.split("\n")


@pytest.mark.skipif(not shutil.which("nsenter"), reason="no nsenter here")
def test_the_old_root_is_gone_from_the_namespace_not_only_outside_the_root(sandbox):
    """What a chroot would leave: root entering the worker's mount namespace lands
    in the namespace's own root.  After ``pivot_root`` and the unmount that is the
    jail's tmpfs, and the machine's root file system is not mounted anywhere in it
    (a chroot would leave it mounted, the jail beneath).  Control: the same look
    into this process's own namespace finds both."""
    here = _seen_from_namespace_of(os.getpid(), sandbox.run_dir)
    assert here[0] == "run-folder" and " - tmpfs " not in here[1], here
    box: list = []

    def sleeper() -> None:
        try:
            box.append(
                student_value(
                    sandbox, "def f():\n    import time\n    time.sleep(6)\n    return 1\n"
                )
            )
        except BaseException as exc:  # shown by the assertion below
            box.append(exc)

    worker = threading.Thread(target=sleeper)
    worker.start()
    try:
        deadline = time.monotonic() + 30
        while not (pids := pids_of_uid(sandbox.uid)) and time.monotonic() < deadline:
            if not worker.is_alive():
                break
            time.sleep(0.02)
        assert pids, ("the worker never started", box)
        seen = _seen_from_namespace_of(pids[0], sandbox.run_dir)
    finally:
        worker.join()
    assert box == [1]
    assert "run-folder" not in seen, seen
    root_lines = [line for line in seen if " / / " in line]
    assert len(root_lines) == 1 and " - tmpfs " in root_lines[0], seen


GRADERS_PROC = """
import os

def f():
    seen = {{}}
    for what in ("cmdline", "environ", "cwd", "status"):
        path = "/proc/{pid}/" + what
        try:
            os.readlink(path) if what == "cwd" else open(path, "rb").read(200)
            seen[what] = "read"
        except OSError as exc:
            seen[what] = type(exc).__name__
    seen["listed"] = sorted(int(p) for p in os.listdir("/proc") if p.isdigit())
    return seen
"""


def test_the_graders_proc_entries_are_not_in_the_workers_pid_namespace(sandbox):
    """The grader's command line names SUBMISSIONS; in the worker's pid namespace the
    grader has no entry (the worker is pid 1 there).  Control: this process reads them."""
    source = GRADERS_PROC.format(pid=os.getpid())
    here = in_this_process(source)
    assert {k: v for k, v in here.items() if k != "listed"} == dict.fromkeys(
        ("cmdline", "environ", "cwd", "status"), "read"
    )
    assert os.getpid() in here["listed"]
    seen = student_value(sandbox, source)
    assert seen.pop("listed") == [1], seen
    assert set(seen.values()) == {"FileNotFoundError"}, seen


# --------------------------------------------------- the zygote's jail, as system calls
#: a worker's mount table, what does not depend on the machine's numbering: mount
#: point, per-mount options, file-system type, super-block options (the working
#: directory's name differs per worker: left out)
TABLE = """
def f():
    rows = []
    for line in open("/proc/self/mountinfo"):
        left, right = line.split(" - ", 1)
        fields, after = left.split(), right.split()
        if fields[4] not in ("/proc",) and not fields[4].startswith("/sandbox"):
            rows.append([fields[4], fields[5], after[0], after[2]])
    return sorted(rows)
"""


def _table(monkeypatch, zygote_on: bool) -> list:
    monkeypatch.setenv("RLGRADER_ZYGOTE", "1" if zygote_on else "0")
    with Sandbox(level=NAMESPACE) as sb:
        assert sb.zygote is zygote_on
        rows = student_value(sb, TABLE)
    # each sandbox's run folder has a name of its own
    return [[re.sub(r"rlgrader-run-[^/]+", "RUN", row[0]), *row[1:]] for row in rows]


def test_the_zygotes_jail_is_the_scripts(monkeypatch):
    """The zygote's worker builds its root with system calls (``build_root``) from the
    same steps the shell script renders (``jail.namespace_steps``): the two mount
    tables are the same, read-only binds, flags and sizes included.  Control: steps
    whose binds are left writable give another table."""
    native, script = _table(monkeypatch, True), _table(monkeypatch, False)
    assert native == script
    assert any("ro" in row[1].split(",") for row in native)  # the binds are there, read-only

    from grader.engine.sandbox import jail

    steps = jail.namespace_steps

    def writable(*args, **kwargs):
        return [["bind", *st[1:]] if st[0] == "bind_ro" else st for st in steps(*args, **kwargs)]

    monkeypatch.setattr(jail, "namespace_steps", writable)
    assert _table(monkeypatch, True) != script
