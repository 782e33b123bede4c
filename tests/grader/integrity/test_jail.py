"""The jail's gaps closed: kernel keys, System V IPC, new namespaces, ptrace.

Each attack runs as a student's function in a real worker, at the detected level
(``namespace`` here) and at ``process`` (the seccomp filter holds at every
level).  Each comes with its control: the same call in this (the grader's own)
process succeeds, so the test shows the fence, not a call that never works.
Honest code beside it (fork, threads, subprocesses, a process pool) still runs.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import textwrap

import pytest

from grader.engine.sandbox import NAMESPACE, PROCESS, Sandbox
from grader.engine.sandbox.processes import pids_of_uid
from grader.engine.worker import seccomp

CALLS = """
import ctypes, os
libc = ctypes.CDLL(None, use_errno=True)
NR = {nr!r}

def call(name, *args):
    ctypes.set_errno(0)
    r = libc.syscall(NR[name], *args)
    return [int(r), ctypes.get_errno()]

BUF = ctypes.create_string_buffer(64)  # a struct flock, zeroed
"""

ATTACKS = {
    # KEYCTL_GET_KEYRING_ID of the user keyring: the keyring is per uid and outlives us
    "keyctl": "call('keyctl', 0, -4, 0)",
    "add_key": "call('add_key', b'user', b'leak', b'secret', 6, -4)",
    "shmget": "call('shmget', 0x5EC2E7, 4096, 0o1666)",  # IPC_CREAT | 0666
    "semget": "call('semget', 0x5EC2E7, 1, 0o1666)",
    "msgget": "call('msgget', 0x5EC2E7, 0o1666)",
    # POSIX message queues outlive their process too (O_CREAT | O_RDWR)
    "mq_open": "call('mq_open', b'rlgrader-leak', 0o102, 0o666, 0)",
    "unshare_user": "[int(libc.unshare(0x10000000)), ctypes.get_errno()]",
    "unshare_net": "[int(libc.unshare(0x40000000)), ctypes.get_errno()]",
    "ptrace_traceme": "call('ptrace', 0, 0, 0, 0)",
    "mount_proc": "call('mount', b'proc', b'/tmp', b'proc', 0, 0)",
    "bpf": "call('bpf', 0, 0, 0)",
    # a lock or a watch on a file every worker sees (a read-only bind): a channel from
    # the hidden worker to the public one, or between two students' workers
    "flock_shared_file": "call('flock', os.open('/usr/bin/env', os.O_RDONLY), 6)",  # EX|NB
    "flock_shared_folder": "call('flock', os.open('/usr', os.O_RDONLY), 5)",  # SH|NB
    "fcntl_setlk": "call('fcntl', os.open('/usr/bin/env', os.O_RDONLY), 6, BUF)",
    "fcntl_getlk": "call('fcntl', os.open('/usr/bin/env', os.O_RDONLY), 5, BUF)",
    "fcntl_ofd_setlk": "call('fcntl', os.open('/usr/bin/env', os.O_RDONLY), 37, BUF)",
    "fcntl_lease": "call('fcntl', os.open('/usr/bin/env', os.O_RDONLY), 1024, 0)",
    "fcntl_dnotify": "call('fcntl', os.open('/usr', os.O_RDONLY), 1026, 0x80000001)",
    "inotify": "call('inotify_init1', 0)",
    "fanotify": "call('fanotify_init', 0, 0)",
}
#: fcntl's commands honest code uses (``open``, ``subprocess``, non-blocking pipes) still work
HONEST_FCNTL = (
    "fd = os.open('/usr/bin/env', os.O_RDONLY)\n"
    "return [call('fcntl', fd, 1, 0)[1], call('fcntl', fd, 3, 0)[1], "  # F_GETFD, F_GETFL
    "call('fcntl', fd, 4, os.O_NONBLOCK)[1], call('fcntl', fd, 0, 100)[1]]"  # F_SETFL, F_DUPFD
)
EPERM = 1


def _numbers() -> dict[str, int]:
    import platform

    return seccomp.ARCHES[platform.machine()][1]


def _levels() -> list[str]:
    with Sandbox() as sb:
        detected = sb.level
    return sorted({detected, PROCESS})


@pytest.fixture(scope="module", params=_levels())
def sandbox(request):
    with Sandbox(level=request.param) as sb:
        yield sb


def _question(sb: Sandbox, body: str, limit: float, prelude: str = ""):
    """``body`` as a student's function ``f`` (after ``prelude``), run once; its run."""
    source = prelude + "\ndef f():\n" + textwrap.indent(body, "    ") + "\n"
    statements = [{"cell": 1, "lineno": 1, "source": source}]
    plans = [{"qid": "t.f", "kind": "function", "name": "f", "cases": [{"kind": "call"}]}]
    return sb.run(statements, plans, {"t.f": limit}).questions["t.f"]


def run_student(sb: Sandbox, body: str):
    """The value ``f`` returned, with the syscall helper of :data:`CALLS` at hand."""
    run = _question(sb, body, 30.0, prelude=CALLS.format(nr=_numbers()))
    frame = run.cases.get(0)
    assert frame is not None and frame.get("ok"), run
    return frame["value"]


@pytest.mark.parametrize("name", sorted(ATTACKS))
def test_the_call_is_refused_in_the_worker(sandbox, name):
    got = run_student(sandbox, f"return {ATTACKS[name]}")
    assert got == [-1, EPERM], (sandbox.level, name, got)


def test_honest_fcntl_calls_still_work(sandbox):
    assert run_student(sandbox, HONEST_FCNTL) == [0, 0, 0, 0]


def test_control_the_same_calls_work_in_the_graders_process():
    libc = ctypes.CDLL(None, use_errno=True)
    nr = _numbers()
    assert libc.syscall(nr["keyctl"], 0, -4, 0) >= 0  # the user keyring's id
    shm = libc.syscall(nr["shmget"], 0, 4096, 0o1600)  # IPC_PRIVATE: removed below
    assert shm >= 0
    assert libc.shmctl(shm, 0, None) == 0  # IPC_RMID
    fd = os.open("/usr/bin/env", os.O_RDONLY)
    try:
        assert libc.syscall(nr["flock"], fd, 6) == 0  # the lock a worker is refused
        assert libc.syscall(nr["flock"], fd, 8) == 0  # LOCK_UN
    finally:
        os.close(fd)
    watch = libc.syscall(nr["inotify_init1"], 0)
    assert watch >= 0
    os.close(watch)
    name = f"rlgrader-control-{os.getpid()}".encode()
    queue = libc.syscall(nr["mq_open"], name, 0o302, 0o600, 0)  # O_CREAT | O_EXCL | O_RDWR
    assert queue >= 0
    os.close(queue)
    assert libc.syscall(nr["mq_unlink"], name) == 0


def test_honest_code_still_forks_threads_and_pools(sandbox):
    body = (
        "import os, threading, subprocess\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    os._exit(7)\n"
        "status = os.waitpid(pid, 0)[1] >> 8\n"
        "box = []\n"
        "t = threading.Thread(target=lambda: box.append(1)); t.start(); t.join()\n"
        "rc = subprocess.run(['/bin/true']).returncode\n"
        "return [status, len(box), rc]\n"
    )
    assert run_student(sandbox, body) == [7, 1, 0]


def test_a_process_pool_still_works_at_the_process_level():
    body = (
        "import multiprocessing as mp\n"
        "with mp.get_context('fork').Pool(2) as pool:\n"
        "    return pool.map(abs, [-1, -2, -3])\n"
    )
    with Sandbox(level=PROCESS) as sb:
        assert run_student(sb, body) == [1, 2, 3]


def test_without_the_filter_ipc_objects_still_die_with_a_namespace_worker():
    """The second fence: with seccomp off, a System V segment one worker creates is
    gone for the next (the IPC namespace dies with the worker) and never reaches
    the machine's own IPC table."""
    with Sandbox() as probe:
        if probe.level != NAMESPACE:
            pytest.skip("no namespaces on this machine")
    key = 0x5EC2E8
    with Sandbox(seccomp=False) as sb:
        made = run_student(sb, f"return call('shmget', {key}, 4096, 0o1666)")
        assert made[0] >= 0, made  # created: the filter is really off
        again = run_student(sb, f"return call('shmget', {key}, 0, 0)")
        assert again == [-1, 2], again  # ENOENT: not there for the next worker
    table = subprocess.run(["ipcs", "-m"], capture_output=True, text=True).stdout
    assert f"0x{key:08x}" not in table


def test_the_filter_program_is_well_formed_for_both_machines():
    for machine in seccomp.ARCHES:
        prog = seccomp.program(machine)
        assert prog is not None and len(prog) % 8 == 0 and len(prog) // 8 < 256
    assert seccomp.program("sparc64") is None


# --------------------------------------------------------------------------- cgroups
def _cgroups_here() -> bool:
    with Sandbox(level=PROCESS) as sb:
        run_student(sb, "return 1")
        return sb.limits_note.startswith("cgroup")


needs_cgroups = pytest.mark.skipif(not _cgroups_here(), reason="no writable cgroups here")

TREE_HOG = (
    "import os, time\n"
    "kids = []\n"
    "for _ in range(4):\n"
    "    pid = os.fork()\n"
    "    if pid == 0:\n"
    "        block = bytearray(700 * 2**20)\n"  # each far below the 2 GiB of RLIMIT_AS
    "        for i in range(0, len(block), 4096):\n"
    "            block[i] = 1\n"
    "        time.sleep(3)\n"
    "        os._exit(0)\n"
    "    kids.append(pid)\n"
    "return sorted(os.waitpid(k, 0)[1] for k in kids)\n"
)


@needs_cgroups
def test_memory_is_limited_for_the_whole_tree():
    """Four children of 700 MB each: every one is within its own address-space limit,
    together they hold 2.8 GB.  In the worker's cgroup the tree shares 2 GiB, so the
    kernel kills some of them; without the cgroup (the control) all four live."""
    with Sandbox(cgroups=False) as plain:
        assert run_student(plain, TREE_HOG) == [0, 0, 0, 0]
    with Sandbox() as sb:
        statuses = run_student(sb, TREE_HOG)
        assert sb.limits_note.startswith("cgroup"), sb.limits_note
    assert any(s != 0 for s in statuses), statuses  # SIGKILLed by the memory cgroup


SPINNERS = (
    "import os\n"
    "for _ in range(30):\n"
    "    if os.fork() == 0:\n"
    "        os.setsid()\n"
    "        while True:\n"
    "            pass\n"
    "while True:\n"
    "    pass\n"
)
HONEST = "x = 0\nfor i in range(12_000_000):\n    x += i\nreturn x\n"  # about 1 s of CPU


def _neighbours(cgroups: bool) -> tuple[str, object]:
    """A spinner's worker and an honest student's, side by side on this machine."""
    import threading
    import time

    spinning: list[Sandbox] = []

    def spin() -> None:
        with Sandbox(cgroups=cgroups) as sb:
            spinning.append(sb)
            _question(sb, SPINNERS, 120.0)  # until aborted below

    spinner = threading.Thread(target=spin)
    spinner.start()
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (
        spinning and len(pids_of_uid(spinning[0].uid)) >= 30
    ):
        time.sleep(0.05)  # until the spinners are up
    try:
        with Sandbox(cgroups=cgroups) as sb:
            run = _question(sb, HONEST, 3.0)
    finally:
        spinning[0].abort()  # the spinners stay up for as long as the honest worker runs
        spinner.join()
    return run.ended, (run.cases.get(0) or {}).get("value")


@needs_cgroups
def test_a_neighbours_spinners_cannot_push_an_honest_worker_past_its_limit():
    """Thirty setsid spinners beside an honest worker with a 3 s limit: measured in
    wall-clock time (the control, no cgroups) the honest worker times out; measured
    in its own cgroup's CPU time, with an equal CPU share, it finishes."""
    assert _neighbours(cgroups=False)[0] == "timeout"
    ended, value = _neighbours(cgroups=True)
    assert ended == "done" and value == sum(range(12_000_000))
