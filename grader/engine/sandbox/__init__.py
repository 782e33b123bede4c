"""Run a student's code in a separate, locked-down process (the worker).

One :class:`Sandbox` per grading process prepares a run directory holding only
:mod:`grader.engine.worker` and a copy of the public ``assignments`` package, finds out
once which isolation this machine allows (:func:`detect_isolation`), and starts
one worker per notebook (:meth:`Sandbox.run`).

Isolation levels, strongest first (the level used is recorded in the gradebook):

``namespace``
    Mount, network, pid, IPC, UTS and cgroup namespaces (:mod:`.jail`): the root
    is an empty tmpfs, entered by ``pivot_root`` (the old root detached), with
    read-only bind mounts of only what Python needs (the system's ``/usr``,
    ``/lib``, ``/etc``, the interpreter's prefixes and the site-packages of numpy
    and gymnasium, the run directory's ``lib``); the grader's packages are hidden
    under empty tmpfs mounts if they sit inside one of those; no network; a
    private ``/proc``; private ``/tmp``, ``/dev/shm`` and working directory, each
    a tmpfs bounded in bytes and inodes; the worker runs as an unprivileged uid
    with no capabilities and ``no_new_privs``.  ``solutions/``, ``grader/``, the
    tests, the notebooks, the submissions, the output folder and the caches simply
    do not exist for it.
``uid``
    No namespaces (e.g. inside Gradescope's container), but root: the worker runs
    as an unprivileged uid in a private 0700 directory (with a private
    ``hidepid`` ``/proc``, private temporary folders and IPC where a mount namespace
    can be had; a run refuses to start if the uid could read the grader's files).
    It can read what file permissions let any user read, so the grader's files
    must not be world readable (``gradescope`` sets that up).
``process``
    Neither: a plain subprocess with the limits below, a clean environment, a
    private working directory and an explicit ``sys.path`` without the grader's
    packages.  It keeps honest mistakes apart, not a determined cheat.

At every level: resource limits (CPU seconds, address space, processes, file
size, open files), wall-clock deadlines enforced here (the whole process tree is
killed), student output drained into bounded buffers, and results only as
length-prefixed JSON frames on a dedicated pipe, decoded with ``json.loads``.
"""

from __future__ import annotations

import compileall
import contextlib
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from grader.engine import profile
from grader.engine import worker as worker_package
from grader.engine.sandbox import apart, cgroups, processes, zygote
from grader.engine.sandbox.cgroups import NOTE_NONE
from grader.engine.sandbox.frames import split_frames
from grader.engine.sandbox.interpreter import stdlib_paths, worker_python
from grader.engine.sandbox.jail import (
    LEVELS,
    NAMESPACE,
    PROCESS,
    UID,
    _minimal,
    _package_dirs,
    _site_dirs,
    _stdlib_paths,
    namespace_command,
    namespace_script,
    uid_command,
    worker_env,
)
from grader.engine.sandbox.records import Limits, QuestionRun, SessionResult, WorkerStartError
from grader.engine.sandbox.rundirs import (
    _OWN_RUN_DIRS,
    RUN_PREFIX,
    remove_own_run_dirs,
    remove_stale_run_dirs,
)

__all__ = [
    "LEVELS",
    "NAMESPACE",
    "PROCESS",
    "UID",
    "Limits",
    "QuestionRun",
    "Sandbox",
    "SessionResult",
    "WorkerStartError",
    "remove_own_run_dirs",
    "remove_stale_run_dirs",
    "set_slot",
]

#: the worker package's name inside the sandbox (``grader`` itself is never importable there)
WORKER_PACKAGE = "rlworker"

_slot = 0


def set_slot(slot: int) -> None:
    """Which job slot this process is (names the workers' directories; uids are
    allocated per sandbox by :func:`processes.allocate_uid`)."""
    global _slot
    _slot = int(slot)


class Sandbox:
    """Starts workers; one instance per grading process (see the module docstring)."""

    def __init__(
        self,
        *,
        hidden: list[str | os.PathLike] = (),
        limits: Limits | None = None,
        level: str | None = None,
        seccomp: bool = True,
        cgroups: bool = True,
    ):
        self.limits = limits or Limits()
        self.seccomp = seccomp  #: install the worker's seccomp filter (worker/seccomp.py)
        #: one cgroup per worker (sandbox/cgroups.py); ``limits_note`` says if it worked
        self.cgroups = cgroups and os.environ.get("RLGRADER_CGROUPS", "1") != "0"
        self.limits_note = NOTE_NONE
        self.run_dir = Path(tempfile.mkdtemp(prefix=f"{RUN_PREFIX}{os.getpid()}-"))
        _OWN_RUN_DIRS.add(self.run_dir)
        self._live: dict[int, tuple[subprocess.Popen, str]] = {}
        os.chmod(self.run_dir, 0o711)
        self.lib = self.run_dir / "lib"
        self.lib.mkdir()
        shutil.copytree(
            Path(worker_package.__file__).parent,
            self.lib / WORKER_PACKAGE,
            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"),
        )
        assignments_dir = _package_dirs("assignments")[0]
        shutil.copytree(
            assignments_dir,
            self.lib / "assignments",
            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"),
        )
        # bytecode compiled here, once: the worker runs with -B from a read-only lib,
        # so it would otherwise compile every module of both packages at every start
        compileall.compile_dir(self.lib, quiet=2, force=True)
        for root, dirs, files in os.walk(self.run_dir):
            for d in dirs:
                os.chmod(os.path.join(root, d), 0o755)
            for f in files:
                os.chmod(os.path.join(root, f), 0o644)
        os.chmod(self.run_dir, 0o711)
        (self.run_dir / "work").mkdir(mode=0o711)
        (self.run_dir / "root").mkdir(mode=0o755)
        self.sys_path = [str(self.lib), *_stdlib_paths(), *_site_dirs()]
        self._sys_paths: dict[str, list[str]] = {}
        self.hidden = _minimal([*map(str, hidden), *_package_dirs("solutions", "grader")])
        self._counter = 0
        self._uid: int | None = None
        self._uid_lock: int | None = None
        self._hidden_uid: int | None = None
        self._hidden_uid_lock: int | None = None
        self._closing = threading.RLock()
        self._zygotes: dict[str, zygote.Zygote] = {}  #: interpreter -> its zygote
        self.zygote = zygote.wanted()  #: fork workers from a zygote (sandbox/zygote.py)
        self.halted = False  #: set by :meth:`halt`: no worker starts any more
        processes.become_subreaper()
        self.level = level or os.environ.get("RLGRADER_ISOLATION") or self.detect_isolation()
        if self.level not in LEVELS:
            raise ValueError(f"unknown isolation level {self.level!r}; one of {LEVELS}")

    # ------------------------------------------------------------------ set-up
    def close(self) -> None:
        self.abort()

    def abort(self) -> None:
        """Kill every worker still running (with its whole tree) and remove the run
        folder; safe from a signal handler or another thread, and more than once."""
        self.halt()  # each worker's owner still closes its pipe (see _stop)
        zygote.close_all(self)
        shutil.rmtree(self.run_dir, ignore_errors=True)
        _OWN_RUN_DIRS.discard(self.run_dir)
        with self._closing:  # one close of each lock file, whichever thread is first
            locks = [self._uid_lock, self._hidden_uid_lock]
            self._uid = self._uid_lock = self._hidden_uid = self._hidden_uid_lock = None
        for lock in locks:
            if lock is not None:
                os.close(lock)

    def __enter__(self) -> Sandbox:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def uid(self) -> int:
        """The unprivileged uid of this sandbox's workers (see :func:`processes.allocate_uid`)."""
        with self._closing:
            if self._uid is None:
                self._uid, self._uid_lock = processes.allocate_uid()
            return self._uid

    @property
    def hidden_uid(self) -> int:
        """A second uid, for the worker of the hidden cases when it runs alongside the
        public one (killing one worker's uid must not touch the other's processes)."""
        with self._closing:
            if self._hidden_uid is None:
                self._hidden_uid, self._hidden_uid_lock = processes.allocate_uid()
            return self._hidden_uid

    def detect_isolation(self) -> str:
        """The strongest level whose probe worker starts and reports the expected uid."""
        for level in LEVELS:
            if level != PROCESS and (os.geteuid() != 0 or not shutil.which("setpriv")):
                continue
            if level == NAMESPACE and not shutil.which("unshare"):
                continue
            try:
                frame = self._probe(level)
            except Exception:  # noqa: BLE001 -- any failure means: not available here
                continue
            if frame and (level == PROCESS or frame.get("uid") == self.uid):
                return level
        raise RuntimeError("could not start even a plain worker process")

    def _probe(self, level: str) -> dict | None:
        frames = []
        proc, read_fd, cwd = self._start(level, {"probe": True})
        try:
            deadline = time.monotonic() + 30
            buf = bytearray()
            while time.monotonic() < deadline:
                ready, _, _ = select.select([read_fd], [], [], 0.5)
                if ready:
                    chunk = os.read(read_fd, 65536)
                    if not chunk:
                        break
                    buf += chunk
                    frames += split_frames(buf, self.limits.max_frame_bytes)
                    if frames:
                        break
        finally:
            self._stop(proc, read_fd, cwd, level)
        return frames[0] if frames else None

    def sys_path_for(self, level: str) -> list[str]:
        """The worker's ``sys.path``: the standard library of the interpreter it runs."""
        python = worker_python(level)
        if python == sys.executable:
            return self.sys_path
        if python not in self._sys_paths:
            try:
                std = list(stdlib_paths(python))
            except (OSError, subprocess.SubprocessError, ValueError) as exc:
                raise WorkerStartError(f"{python} could not be asked its paths: {exc}") from None
            self._sys_paths[python] = [str(self.lib), *std, *_site_dirs()]
        return self._sys_paths[python]

    # ----------------------------------------------------------------- process
    def _start(self, level: str, request: dict[str, Any], uid: int | None = None):
        if self.halted:
            raise WorkerStartError("the sandbox was stopped")
        if uid is None and level != PROCESS:
            uid = self.uid
        with self._closing:
            self._counter += 1
            counter = self._counter
        read_fd, write_fd = os.pipe()
        fd_arg = str(write_fd)
        cwd = (
            f"/sandbox-{_slot}-{counter}"
            if level == NAMESPACE
            else str(self.run_dir / "work" / f"{_slot}-{counter}")
        )
        env = worker_env(cwd, self.lib)
        # -s -S -P and a clean environment instead of -I, which would also drop
        # PYTHONHASHSEED (set iteration order, hence grading, must be reproducible)
        python = [
            worker_python(level),
            "-s",
            "-S",
            "-P",
            "-B",
            "-m",
            WORKER_PACKAGE,
            "--fd",
            fd_arg,
        ]
        env_argv = ["/usr/bin/env", "-i", *(f"{k}={v}" for k, v in env.items())]
        if level == NAMESPACE:
            script = namespace_script(
                str(self.run_dir / "root"),
                self.lib,
                self.hidden,
                cwd,
                uid,
                self.limits.tmpfs_bytes,
                env_argv + python,
            )
            cmd = namespace_command(script)
        else:
            os.mkdir(cwd, 0o700)
            if level == UID:
                os.chown(cwd, uid, uid)
                needs = (worker_python(level), *self.sys_path_for(level))
                cmd = uid_command(uid, env_argv + python, keep=str(self.run_dir), needs=needs)
            else:
                cmd = env_argv + python
        request = {
            "protocol": worker_package.PROTOCOL,
            "seccomp": self.seccomp,
            "sys_path": self.sys_path_for(level),
            "cwd": cwd,
            **request,
        }
        group = None
        if self.cgroups:
            group, self.limits_note = cgroups.for_worker(
                f"{os.getpid()}-{counter}", self.limits.memory_bytes, self.limits.nproc
            )
            if group is not None:
                cmd = group.join_command(cmd)
        try:
            if self.zygote and level != UID:  # uid: jail.uid_command's private /tmp, IPC
                proc = zygote.fork_worker(self, level, uid, env, group, write_fd, cwd)
            else:
                proc = processes.popen_worker(cmd, write_fd, self.run_dir)
        except BaseException as exc:
            os.close(read_fd)
            if group is not None:
                group.remove()
            if isinstance(exc, OSError):
                raise WorkerStartError(f"{cmd[0]} could not be started: {exc}") from None
            raise
        finally:
            os.close(write_fd)
        proc.cgroup = group  # type: ignore[attr-defined]
        proc.uid = uid  # type: ignore[attr-defined]
        self._live[proc.pid] = (proc, level)
        proc.drains = [
            processes.Drain(proc.stdout, self.limits.max_output_bytes),  # type: ignore[attr-defined]
            processes.Drain(proc.stderr, self.limits.max_output_bytes),
        ]
        for d in proc.drains:  # type: ignore[attr-defined]
            d.start()
        with contextlib.suppress(BrokenPipeError, OSError):
            proc.stdin.write(json.dumps(request).encode())
            proc.stdin.close()
        return proc, read_fd, cwd

    def _stop(self, proc: subprocess.Popen, read_fd: int, cwd: str, level: str) -> None:
        """Kill the worker's tree and tidy up; only its owner calls this (a second close
        of the pipe, from another thread, would close whatever that number is by then)."""
        self._kill(proc, level)
        for d in proc.drains:  # type: ignore[attr-defined]
            d.join(timeout=2)
        with contextlib.suppress(OSError):
            os.close(read_fd)
        if level != NAMESPACE:
            shutil.rmtree(cwd, ignore_errors=True)

    def _kill(self, proc: subprocess.Popen, level: str) -> None:
        """Kill a live worker's whole tree and sweep what it left (idempotent)."""
        if proc.pid not in self._live:
            return  # already killed (by abort)
        uid = getattr(proc, "uid", None)
        processes.stop_worker(proc, level, uid if level != PROCESS else None)
        if (group := getattr(proc, "cgroup", None)) is not None:
            profile.worker_rest(proc)  # its exit (and a question cut short), with its start
            group.remove()  # every member, setsid or not, then the folders
        if level == UID and uid is not None:  # no private /tmp here: sweep what it left
            processes.remove_files_of(uid)
        self._live.pop(proc.pid, None)

    # ------------------------------------------------------------------- run
    def run(self, statements, questions, time_limits, *, seed=0, uid=None) -> SessionResult:
        """Run ``questions`` (worker plans) against ``statements`` as ``uid`` (default
        :attr:`uid`), each under ``time_limits[qid]``, restarting after a timeout or a
        crash (cases that came back are kept): :func:`apart.run_share`."""
        return apart.run_share(self, statements, questions, time_limits, seed, uid)

    def run_apart(self, statements, public, hidden, time_limits, *, seed=0, echo=None):
        """``(P, H)``: the ``public`` and the ``hidden`` plans in workers that share
        nothing writable, at the same time where the level allows (and ``E``, the
        ``echo`` plans, if given): :func:`apart.run_apart`."""
        return apart.run_apart(self, statements, public, hidden, time_limits, seed, echo)

    def halt(self) -> None:
        """Kill every live worker and start no more (their owners close their pipes)."""
        self.halted = True
        for proc, level in list(self._live.values()):
            with contextlib.suppress(Exception):
                self._kill(proc, level)
