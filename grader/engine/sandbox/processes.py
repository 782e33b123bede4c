"""Worker processes' lifecycle: uids, output drains, killing whole trees, reaping.

Guards the machine against what a worker leaves behind: each sandbox holds its own
unprivileged uid under a lock (:func:`allocate_uid`), so "kill every process of
that uid" concerns it alone; the grader becomes a subreaper, so orphans of a
worker are reaped here rather than lingering as zombies; student output is drained
into bounded buffers (:class:`Drain`) so a chatty worker never blocks on a full
pipe; and an exit status becomes a sentence (:func:`exit_detail`).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from grader.errors import SandboxUnavailableError

#: the unprivileged uids workers run as: one per sandbox, see _allocate_uid
BASE_UID = 61000
UID_RANGE = 4000


class Drain(threading.Thread):
    """Reads a pipe to its end, keeping the first ``cap`` bytes."""

    def __init__(self, stream, cap: int):
        super().__init__(daemon=True)
        self.stream, self.cap, self.kept, self.total = stream, cap, bytearray(), 0

    def run(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            while chunk := self.stream.read(65536):
                self.total += len(chunk)
                if len(self.kept) < self.cap:
                    self.kept += chunk[: self.cap - len(self.kept)]

    def text(self) -> str:
        return self.kept.decode("utf-8", "replace")


def popen_worker(cmd: list[str], result_fd: int, cwd) -> subprocess.Popen:
    """A worker started as its own command line (``RLGRADER_ZYGOTE=0``), in a session of
    its own, with only ``result_fd`` passed beside its pipes."""
    return subprocess.Popen(
        cmd,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        pass_fds=(result_fd,),
        start_new_session=True,
        cwd=str(cwd),
        env={"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "LANG": "C.UTF-8"},
    )


def exit_detail(returncode: int | None, stderr: str) -> str:
    if returncode is not None and returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        reason = {
            "SIGKILL": "killed (out of memory, or a limit)",
            "SIGSEGV": "crashed (SIGSEGV)",
            "SIGXCPU": "ran out of CPU time",
            "SIGXFSZ": "wrote a file that was too large",
        }
        return f"the worker process was {reason.get(name, name)}"
    tail = stderr.strip().splitlines()[-1:] if stderr.strip() else []
    text = f"the worker process exited (status {returncode})"
    if tail and "MemoryError" in tail[0]:
        text += ": out of memory"
    return text


def allocate_uid() -> tuple[int, int]:
    """A uid no other sandbox on this machine is using, and the lock that keeps it ours.

    Each sandbox (each grading process, even of concurrent grader runs) gets its own
    uid, held by an exclusive ``flock`` for its lifetime, and only a uid that owns no
    process at all (no zombie of an earlier run either): the process limit and the
    "kill every process of the uid" clean-up then concern this sandbox alone.
    """
    lock_dir = Path(tempfile.gettempdir())
    for uid in range(BASE_UID, BASE_UID + UID_RANGE):
        fd = os.open(lock_dir / f"rlgrader-uid-{uid}.lock", os.O_CREAT | os.O_RDWR, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        if pids_of_uid(uid):
            os.close(fd)
            continue
        return uid, fd
    raise SandboxUnavailableError(f"no free uid in {BASE_UID}..{BASE_UID + UID_RANGE - 1}")


def become_subreaper() -> None:
    """Orphaned descendants of workers are reparented to this process (and reaped by
    :func:`reap`) instead of to an init that may never reap them (zombies would count
    against the next worker's process limit)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def reap() -> None:
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


def pids_of_uid(uid: int) -> list[int]:
    pids = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            for line in Path(entry.path, "status").read_text().splitlines():
                if line.startswith("Uid:"):
                    if int(line.split()[1]) == uid:
                        pids.append(int(entry.name))
                    break
        except (OSError, ValueError, IndexError):
            continue
    return pids


def kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.kill(pid, signal.SIGKILL)


def stop_worker(proc: subprocess.Popen, level: str, uid: int | None) -> None:
    """Kill the worker ``proc`` and every process it started, and reap them.

    ``namespace``: killing pid 1 of the namespace kills all of it (``unshare``
    reaps it and exits; killing ``unshare`` first would leave a zombie).  ``uid``
    and ``namespace``: every process of the sandbox's uid is killed until none is
    left, so the next worker starts with a clean slate.
    """
    if level == "namespace":
        for pid in children(proc.pid):
            kill(pid)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=2)
    elif level == "uid" and uid is not None:
        for pid in pids_of_uid(uid):
            kill(pid)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    if proc.returncode is None:
        kill(proc.pid)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)
    if uid is not None:
        deadline = time.monotonic() + 5
        while (pids := pids_of_uid(uid)) and time.monotonic() < deadline:
            for pid in pids:
                kill(pid)
            reap()
            time.sleep(0.005)
    reap()


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (children, their children, ...)."""
    out, todo = [], [pid]
    while todo:
        for child in children(todo.pop()):
            out.append(child)
            todo.append(child)
    return out


def kill_descendants(pid: int | None = None, timeout: float = 5.0) -> None:
    """SIGKILL every process below ``pid`` (default: this one) until none is left,
    reaping them; this process is a subreaper, so orphans of its workers stay below it."""
    pid = os.getpid() if pid is None else pid
    deadline = time.monotonic() + timeout
    while (pids := descendants(pid)) and time.monotonic() < deadline:
        for p in pids:
            kill(p)
        reap()
        time.sleep(0.01)
    reap()


#: where a worker at the ``uid`` level could leave files behind for the next one
SHARED_TMP = ("/tmp", "/var/tmp", "/dev/shm", "/run/lock", "/dev/mqueue")
MAX_SWEEP = 50_000  #: entries looked at per sweep


def remove_files_of(uid: int, roots: tuple[str, ...] = SHARED_TMP) -> int:
    """Delete every file, folder and link under ``roots`` that ``uid`` owns (what a
    worker at the ``uid`` level left in the machine's shared temporary folders, where
    a later worker of the same uid would find it); returns how many were removed."""
    removed, seen = 0, 0
    stack = [r for r in roots if os.path.isdir(r)]
    while stack and seen < MAX_SWEEP:
        folder = stack.pop()
        try:
            entries = list(os.scandir(folder))
        except OSError:
            continue
        for entry in entries:
            seen += 1
            try:
                st = entry.stat(follow_symlinks=False)
            except OSError:
                continue
            if st.st_uid == uid:
                if entry.is_dir(follow_symlinks=False):
                    shutil.rmtree(entry.path, ignore_errors=True)
                else:
                    with contextlib.suppress(OSError):
                        os.unlink(entry.path)
                removed += 1
            elif entry.is_dir(follow_symlinks=False):
                stack.append(entry.path)
    return removed
