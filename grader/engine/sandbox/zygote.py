"""The grader's side of the zygote: one process per sandbox that every worker is forked from.

Guards the cost of a worker's start without giving up its isolation.  The zygote
(:mod:`grader.engine.worker.zygote`, run as ``rlworker.zygote``) imports numpy,
gymnasium and ``assignments`` once and never runs student code; for each worker the
sandbox sends it a header (the level, the uid, the environment, the cgroup to join,
the jail's steps: :func:`.jail.namespace_steps`) and the worker's four pipe ends,
and the forked child enters its jail itself and runs the session.  What a worker
receives (statements, plans) goes to it alone, on its own stdin, never through the
zygote, so each worker starts from the zygote's state, which no student's code has
touched.

:class:`ZygoteProc` is as much of :class:`subprocess.Popen` as the sandbox uses
(``pid``, ``returncode``, ``wait``, ``poll``, the pipes): the zygote reaps its
children and reports each one's exit status.  ``RLGRADER_ZYGOTE=0``
(:data:`ZYGOTE_ENV`) starts every worker as its own interpreter again.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import socket
import subprocess
import threading
from pathlib import Path

from grader.engine.sandbox.deadlines import MSG_NO_START
from grader.engine.sandbox.records import WorkerStartError

#: set to 0: no zygote, every worker is an interpreter of its own (the command line)
ZYGOTE_ENV = "RLGRADER_ZYGOTE"
#: how long the zygote may take to import numpy and gymnasium, and to fork a worker
READY_SECONDS = 60.0
FORK_SECONDS = 60.0
#: how long a closed zygote may take to kill and reap its children before it is killed
CLOSE_SECONDS = 5.0
MSG_NO_ZYGOTE = MSG_NO_START.format(detail="its zygote did not: {why}")
MSG_ZYGOTE_GONE = "the worker zygote is gone ({why})"


def wanted() -> bool:
    return os.environ.get(ZYGOTE_ENV, "1") != "0"


class ZygoteProc:
    """A worker forked by the zygote (the parts of ``subprocess.Popen`` the sandbox uses)."""

    def __init__(self, pid: int, stdin, stdout, stderr) -> None:
        self.pid, self.stdin, self.stdout, self.stderr = pid, stdin, stdout, stderr
        self.returncode: int | None = None
        self.args = ["rlworker"]
        self._ended = threading.Event()

    def poll(self) -> int | None:
        return self.returncode

    def wait(self, timeout: float | None = None) -> int | None:
        if not self._ended.wait(timeout):
            raise subprocess.TimeoutExpired(self.args, timeout)
        return self.returncode

    def ended(self, status: int) -> None:
        self.returncode = status
        self._ended.set()


class Zygote:
    """One zygote process, started with ``python`` and the workers' ``sys.path``."""

    def __init__(self, python: str, sys_path: list[str], env: dict[str, str], run_dir: Path):
        self.sock, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.log = run_dir / f"zygote-{os.getpid()}-{id(self)}.log"
        env = {**env, "PYTHONPATH": os.pathsep.join(sys_path)}
        argv = ["/usr/bin/env", "-i", *(f"{k}={v}" for k, v in env.items())]
        argv += [python, "-s", "-S", "-P", "-B", "-m", "rlworker.zygote"]
        with open(self.log, "wb") as log:
            os.chmod(self.log, 0o600)
            self.proc = subprocess.Popen(
                [*argv, "--fd", str(theirs.fileno()), "--parent", str(os.getpid())],
                pass_fds=(theirs.fileno(),),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=log,
                start_new_session=True,
                cwd=str(run_dir),
                env={"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "LANG": "C.UTF-8"},
            )
        theirs.close()
        self._lock = threading.Lock()
        self._started: queue.Queue = queue.Queue()
        self._procs: dict[int, ZygoteProc] = {}
        self._early: dict[int, int] = {}  #: statuses of children not registered yet
        self.gone = ""
        self.sock.settimeout(READY_SECONDS)
        try:
            first = json.loads(self.sock.recv(4096) or b"{}")
        except (OSError, ValueError) as exc:
            first = {"error": str(exc)}
        except BaseException:  # interrupted (SIGINT, SIGTERM): it goes too
            self.close()
            raise
        if first.get("zygote") != "ready":
            why = self._log_tail() or str(first.get("error") or "it exited")
            self.close()
            raise WorkerStartError(MSG_NO_ZYGOTE.replace("{why}", why))
        self.sock.settimeout(None)
        self._reader = threading.Thread(target=self._read, name="rlgrader-zygote", daemon=True)
        self._reader.start()

    def _log_tail(self) -> str:
        with contextlib.suppress(OSError):
            lines = self.log.read_text(errors="replace").strip().splitlines()
            return lines[-1][:300] if lines else ""
        return ""

    def _read(self) -> None:
        while True:
            try:
                msg = self.sock.recv(4096)
            except OSError:
                msg = b""
            if not msg:
                break
            with contextlib.suppress(ValueError):
                obj = json.loads(msg)
                if "started" in obj:
                    self._started.put(obj["started"])
                elif "pid" in obj:
                    with self._lock:
                        proc = self._procs.pop(obj["pid"], None)
                        if proc is None:
                            self._early[obj["pid"]] = obj["status"]
                    if proc is not None:
                        proc.ended(obj["status"])
        self.gone = self.gone or self._log_tail() or "it exited"
        self._started.put(-1)
        with self._lock:
            procs, self._procs = list(self._procs.values()), {}
        for proc in procs:  # their statuses are lost with it
            proc.ended(-signal.SIGKILL)

    def spawn(self, header: dict, result_fd: int) -> ZygoteProc:
        """Fork one worker (``header``: see :mod:`grader.engine.worker.zygote`); its
        result pipe's write end is ``result_fd`` (closed by the caller)."""
        pipes = [os.pipe() for _ in range(3)]  # stdin, stdout, stderr
        theirs = [pipes[0][0], pipes[1][1], pipes[2][1], result_fd]
        try:
            with self._lock:
                if self.gone:
                    raise WorkerStartError(MSG_ZYGOTE_GONE.format(why=self.gone))
                try:
                    socket.send_fds(self.sock, [json.dumps(header).encode()], theirs)
                    pid = self._started.get(timeout=FORK_SECONDS)
                except (OSError, queue.Empty) as exc:
                    why = str(exc) or f"no answer in {FORK_SECONDS:g} s"
                    raise WorkerStartError(MSG_ZYGOTE_GONE.format(why=why)) from None
                if pid <= 0:
                    raise WorkerStartError(MSG_ZYGOTE_GONE.format(why=self.gone or "no fork"))
                proc = ZygoteProc(
                    pid,
                    os.fdopen(pipes[0][1], "wb"),
                    os.fdopen(pipes[1][0], "rb"),
                    os.fdopen(pipes[2][0], "rb"),
                )
                status = self._early.pop(pid, None)
                if status is None:
                    self._procs[pid] = proc
        except BaseException:
            for fd in (pipes[0][1], pipes[1][0], pipes[2][0]):
                with contextlib.suppress(OSError):
                    os.close(fd)
            raise
        finally:
            for fd in theirs[:3]:
                os.close(fd)
        if status is not None:
            proc.ended(status)
        return proc

    def close(self) -> None:
        """Stop the zygote (its workers are the sandbox's to kill)."""
        self.gone = self.gone or "closed"
        with contextlib.suppress(OSError):
            self.sock.shutdown(socket.SHUT_RDWR)
        with contextlib.suppress(OSError):
            self.sock.close()
        try:  # it kills and reaps its children, then exits
            self.proc.wait(timeout=CLOSE_SECONDS)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(OSError):
                self.proc.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout=5)
        with contextlib.suppress(OSError):
            self.log.unlink()


def fork_worker(sandbox, level, uid, env, group, write_fd, cwd) -> ZygoteProc:
    """A worker of ``sandbox`` forked from the zygote of its interpreter (started on
    first use); at ``namespace`` the header carries its jail's steps
    (:func:`jail.namespace_steps`, up to the old root's unmount), which the forked
    child runs as system calls."""
    from grader.engine.sandbox import jail
    from grader.engine.sandbox.interpreter import worker_python

    python = worker_python(level)
    with sandbox._closing:  # noqa: SLF001
        z = sandbox._zygotes.get(python)  # noqa: SLF001
        if z is None:
            z = Zygote(python, sandbox.sys_path_for(level), env, sandbox.run_dir)
            sandbox._zygotes[python] = z  # noqa: SLF001
    header = {
        "level": level,
        "uid": uid,
        "env": env,
        "cgroup_procs": [str(p) for p in group.procs_files] if group is not None else [],
        "proc_option": jail.proc_option()[0] if level == jail.UID else "",
    }
    if level == jail.UID:  # private temporary folders and IPC, as jail.uid_command builds
        header |= {
            "ipc": jail.private_ipc(),
            "private_tmp": sorted(jail.PRIVATE_TMP.items()),
            "tmpfs_inodes": jail.TMPFS_INODES,
            "keep": str(sandbox.run_dir),
        }
    if level == jail.NAMESPACE:
        header["jail"] = jail.namespace_steps(
            str(sandbox.run_dir / "root"),
            sandbox.lib,
            sandbox.hidden,
            cwd,
            uid,
            sandbox.limits.tmpfs_bytes,
        )
    return z.spawn(header, write_fd)


def close_all(sandbox) -> None:
    """Stop every zygote of ``sandbox``."""
    with sandbox._closing:  # noqa: SLF001
        zygotes, sandbox._zygotes = list(sandbox._zygotes.values()), {}  # noqa: SLF001
    for z in zygotes:
        z.close()
