"""Run a student's code in a separate, locked-down process (the worker).

One :class:`Sandbox` per grading process prepares a run directory holding only
:mod:`grader.worker` and a copy of the public ``assignments`` package, finds out
once which isolation this machine allows (:func:`detect_isolation`), and starts
one worker per notebook (:meth:`Sandbox.run`).

Isolation levels, strongest first (the level used is recorded in the gradebook):

``namespace``
    ``unshare --mount --net --pid --fork``: a private mount namespace whose root
    is an empty tmpfs with read-only bind mounts of only what Python needs (the
    system's ``/usr``, ``/lib``, ``/etc``, the interpreter's prefixes and the
    site-packages of numpy and gymnasium, the run directory's ``lib``); the
    grader's packages are hidden under empty tmpfs mounts if they sit inside one
    of those; no network; a private ``/proc``; the worker runs as an unprivileged
    uid (one per sandbox) with no capabilities and ``no_new_privs``, in a private
    tmpfs working directory.  ``solutions/``, ``grader/``, the tests, the
    notebooks, the submissions, the output folder and the caches simply do not
    exist for it.
``uid``
    No namespaces (e.g. inside Gradescope's container), but root: the worker runs
    as an unprivileged uid in a private 0700 directory.  It can read what file
    permissions let any user read, so the grader's files must not be world
    readable (``gradescope`` sets that up).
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

import contextlib
import fcntl
import importlib.util
import json
import os
import select
import shlex
import shutil
import signal
import struct
import subprocess
import sys
import sysconfig
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grader import worker as worker_module
from grader.errors import SandboxUnavailableError

NAMESPACE, UID, PROCESS = "namespace", "uid", "process"
LEVELS = (NAMESPACE, UID, PROCESS)

#: the unprivileged uids workers run as: one per sandbox, see _allocate_uid
BASE_UID = 61000
UID_RANGE = 4000
_slot = 0


def set_slot(slot: int) -> None:
    """Which job slot this process is (names the workers' directories; uids are
    allocated per sandbox by :func:`_allocate_uid`)."""
    global _slot
    _slot = int(slot)


@dataclass(frozen=True)
class Limits:
    """Resource limits of one worker process."""

    memory_bytes: int = 2 * 1024**3
    nproc: int = 64
    fsize_bytes: int = 16 * 1024**2
    nofile: int = 256
    setup_seconds: float = 20.0  #: wall clock for imports and the student's definitions
    max_frame_bytes: int = 64 * 1024**2
    max_output_bytes: int = 64 * 1024  #: of raw stdout/stderr kept (the rest is drained)
    tmpfs_bytes: int = 64 * 1024**2


@dataclass
class QuestionRun:
    """What came back for one question: the cases' outcomes and how the run ended."""

    qid: str
    cases: dict[int, dict] = field(default_factory=dict)
    ended: str = "done"  #: "done" | "timeout" | "crash" | "setup_timeout" | "setup_crash"
    detail: str = ""
    output: str = ""
    seconds: float = 0.0


@dataclass
class SessionResult:
    """All questions of one notebook, plus the notes of running its definitions."""

    questions: dict[str, QuestionRun]
    notes: list[dict] = field(default_factory=list)
    workers: int = 0


class _Drain(threading.Thread):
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


def _package_dirs(*names: str) -> list[str]:
    out = []
    for name in names:
        spec = importlib.util.find_spec(name)
        if spec and spec.submodule_search_locations:
            out += [os.path.realpath(p) for p in spec.submodule_search_locations]
    return out


def _site_dirs() -> list[str]:
    """Directories that must be on the worker's sys.path for numpy and gymnasium."""
    dirs = []
    for name in ("numpy", "gymnasium", "cloudpickle", "typing_extensions", "farama_notifications"):
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            continue
        origin = Path(spec.origin)
        top = origin.parent.parent if origin.name == "__init__.py" else origin.parent
        if str(top) not in dirs:
            dirs.append(str(top))
    return dirs


def _stdlib_paths() -> list[str]:
    paths = sysconfig.get_paths()
    out = []
    for p in (paths["stdlib"], paths["platstdlib"]):
        for cand in (p, os.path.join(p, "lib-dynload")):
            if os.path.isdir(cand) and cand not in out:
                out.append(cand)
    zipped = os.path.join(
        sys.base_prefix, "lib", f"python{sys.version_info[0]}{sys.version_info[1]}.zip"
    )
    return [zipped, *out]


def _minimal(paths: list[str]) -> list[str]:
    """Drop paths inside other paths of the list."""
    real = sorted({os.path.realpath(p) for p in paths if os.path.exists(p)})
    out: list[str] = []
    for p in real:
        if not any(p == q or p.startswith(q.rstrip("/") + "/") for q in out):
            out.append(p)
    return out


class Sandbox:
    """Starts workers; one instance per grading process (see the module docstring)."""

    def __init__(
        self,
        *,
        hidden: list[str | os.PathLike] = (),
        limits: Limits | None = None,
        level: str | None = None,
    ):
        self.limits = limits or Limits()
        self.run_dir = Path(tempfile.mkdtemp(prefix="rlgrader-"))
        os.chmod(self.run_dir, 0o711)
        self.lib = self.run_dir / "lib"
        self.lib.mkdir()
        shutil.copy2(worker_module.__file__, self.lib / "worker.py")
        assignments_dir = _package_dirs("assignments")[0]
        shutil.copytree(
            assignments_dir,
            self.lib / "assignments",
            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"),
        )
        for root, dirs, files in os.walk(self.run_dir):
            for d in dirs:
                os.chmod(os.path.join(root, d), 0o755)
            for f in files:
                os.chmod(os.path.join(root, f), 0o644)
        os.chmod(self.run_dir, 0o711)
        (self.run_dir / "work").mkdir(mode=0o711)
        (self.run_dir / "root").mkdir(mode=0o755)
        self.sys_path = [str(self.lib), *_stdlib_paths(), *_site_dirs()]
        self.hidden = _minimal([*map(str, hidden), *_package_dirs("solutions", "grader")])
        self._counter = 0
        self._uid: int | None = None
        self._uid_lock: int | None = None
        _become_subreaper()
        self.level = level or os.environ.get("RLGRADER_ISOLATION") or self.detect_isolation()
        if self.level not in LEVELS:
            raise ValueError(f"unknown isolation level {self.level!r}; one of {LEVELS}")

    # ------------------------------------------------------------------ set-up
    def close(self) -> None:
        shutil.rmtree(self.run_dir, ignore_errors=True)
        if self._uid_lock is not None:
            os.close(self._uid_lock)
            self._uid, self._uid_lock = None, None

    def __enter__(self) -> Sandbox:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def uid(self) -> int:
        """The unprivileged uid of this sandbox's workers (see :func:`_allocate_uid`)."""
        if self._uid is None:
            self._uid, self._uid_lock = _allocate_uid()
        return self._uid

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
                    frames += _split_frames(buf, self.limits.max_frame_bytes)
                    if frames:
                        break
        finally:
            self._stop(proc, read_fd, cwd, level)
        return frames[0] if frames else None

    # ----------------------------------------------------------------- process
    def _bind_paths(self) -> list[str]:
        system = [
            p
            for p in ("/usr", "/lib", "/lib64", "/lib32", "/bin", "/sbin", "/etc")
            if os.path.lexists(p)
        ]
        python = [
            sys.prefix,
            sys.base_prefix,
            sys.exec_prefix,
            sys.base_exec_prefix,
            os.path.dirname(os.path.realpath(sys.executable)),
            *_site_dirs(),
            str(self.lib),
        ]
        links = [p for p in system if os.path.islink(p)]
        dirs = [p for p in system if p not in links]
        return links + _minimal(dirs + python)

    def _namespace_script(self, cwd: str, argv: list[str]) -> str:
        root = str(self.run_dir / "root")
        q = shlex.quote
        lines = ["set -e", f"R={q(root)}", 'mount -t tmpfs -o size=16m,mode=0755 tmpfs "$R"']
        for p in self._bind_paths():
            if os.path.islink(p):
                lines.append(f'ln -s {q(os.readlink(p))} "$R"{q(p)}')
            else:
                lines.append(
                    f'mkdir -p "$R"{q(p)} && mount --rbind {q(p)} "$R"{q(p)} && '
                    f'mount -o remount,bind,ro "$R"{q(p)}'
                )
        binds = [p for p in self._bind_paths() if not os.path.islink(p)]
        for h in self.hidden:
            if any(h == b or h.startswith(b.rstrip("/") + "/") for b in binds) and os.path.isdir(h):
                lines.append(f'mount -t tmpfs -o size=4k,mode=000 tmpfs "$R"{q(h)}')
        lines += [
            'mkdir -p "$R/proc" && mount -t proc proc "$R/proc"',
            'mkdir -p "$R/dev"',
            'for n in null zero urandom random; do touch "$R/dev/$n"; '
            'mount --bind "/dev/$n" "$R/dev/$n"; done',
            f'mkdir -p "$R"{q(cwd)}',
            f"mount -t tmpfs -o size={self.limits.tmpfs_bytes},mode=0700,uid={self.uid},"
            f'gid={self.uid} tmpfs "$R"{q(cwd)}',
            'mkdir -p -m 1777 "$R/tmp"',
            f'exec chroot "$R" {self._setpriv()} ' + " ".join(q(a) for a in argv),
        ]
        return "\n".join(lines)

    def _setpriv(self) -> str:
        return (
            f"setpriv --reuid={self.uid} --regid={self.uid} --clear-groups --no-new-privs "
            "--inh-caps=-all --bounding-set=-all --"
        )

    def _worker_env(self, cwd: str) -> dict[str, str]:
        return {
            "PATH": "/usr/bin:/bin",
            "HOME": cwd,
            "TMPDIR": cwd,
            "LANG": "C.UTF-8",
            "PYTHONHASHSEED": "0",
            "PYTHONDONTWRITEBYTECODE": "1",
            "PYTHONNOUSERSITE": "1",
            "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1",
            "NUMEXPR_NUM_THREADS": "1",
            "VECLIB_MAXIMUM_THREADS": "1",
            "MPLBACKEND": "Agg",
        }

    def _start(self, level: str, request: dict[str, Any]):
        self._counter += 1
        read_fd, write_fd = os.pipe()
        fd_arg = str(write_fd)
        cwd = (
            f"/sandbox-{_slot}-{self._counter}"
            if level == NAMESPACE
            else str(self.run_dir / "work" / f"{_slot}-{self._counter}")
        )
        env = self._worker_env(cwd)
        # -s -S -P and a clean environment instead of -I, which would also drop
        # PYTHONHASHSEED (set iteration order, hence grading, must be reproducible)
        python = [
            sys.executable,
            "-s",
            "-S",
            "-P",
            "-B",
            str(self.lib / "worker.py"),
            "--fd",
            fd_arg,
        ]
        env_argv = ["/usr/bin/env", "-i", *(f"{k}={v}" for k, v in env.items())]
        if level == NAMESPACE:
            script = self._namespace_script(cwd, env_argv + python)
            cmd = [
                "unshare",
                "--mount",
                "--net",
                "--pid",
                "--fork",
                "--kill-child",
                "sh",
                "-c",
                script,
            ]
        else:
            os.mkdir(cwd, 0o700)
            if level == UID:
                os.chown(cwd, self.uid, self.uid)
                cmd = [*shlex.split(self._setpriv()), *env_argv, *python]
            else:
                cmd = env_argv + python
        request = {
            "protocol": worker_module.PROTOCOL,
            "sys_path": self.sys_path,
            "cwd": cwd,
            **request,
        }
        try:
            proc = subprocess.Popen(
                cmd,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                pass_fds=(write_fd,),
                start_new_session=True,
                cwd=str(self.run_dir),
                env={"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "LANG": "C.UTF-8"},
            )
        finally:
            os.close(write_fd)
        proc.drains = [
            _Drain(proc.stdout, self.limits.max_output_bytes),  # type: ignore[attr-defined]
            _Drain(proc.stderr, self.limits.max_output_bytes),
        ]
        for d in proc.drains:  # type: ignore[attr-defined]
            d.start()
        with contextlib.suppress(BrokenPipeError, OSError):
            proc.stdin.write(json.dumps(request).encode())
            proc.stdin.close()
        return proc, read_fd, cwd

    def _stop(self, proc: subprocess.Popen, read_fd: int, cwd: str, level: str) -> None:
        """Kill the worker and everything it started, then tidy up."""
        if level == NAMESPACE:
            for pid in _children(proc.pid):  # pid 1 of the namespace: its death kills all
                _kill(pid)
            # unshare reaps it and exits; killing unshare first would leave a zombie
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=2)
        elif level == UID:
            for pid in _pids_of_uid(self.uid):
                _kill(pid)
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)
        if proc.returncode is None:
            _kill(proc.pid)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=10)
        if level != PROCESS:  # wait until every process of the slot's uid is gone, so
            deadline = time.monotonic() + 5  # the next worker starts with a clean slate
            while (pids := _pids_of_uid(self.uid)) and time.monotonic() < deadline:
                for pid in pids:
                    _kill(pid)
                _reap()
                time.sleep(0.005)
        _reap()
        for d in proc.drains:  # type: ignore[attr-defined]
            d.join(timeout=2)
        os.close(read_fd)
        if level != NAMESPACE:
            shutil.rmtree(cwd, ignore_errors=True)

    # ------------------------------------------------------------------- run
    def run(
        self,
        statements: list[dict],
        questions: list[dict],
        time_limits: dict[str, float],
        *,
        seed: int = 0,
    ) -> SessionResult:
        """Run ``questions`` (worker plans) against ``statements``, restarting after failures.

        Every question gets ``time_limits[qid]`` seconds of wall clock, counted from
        the end of the previous one.  A question that times out or crashes the worker
        keeps the cases that came back before; the rest run in a fresh worker.
        """
        result = SessionResult(questions={})
        todo = list(questions)
        while todo:
            result.workers += 1
            ended = self._session(statements, todo, time_limits, seed, result)
            done = [q for q in todo if q["qid"] in result.questions]
            todo = [q for q in todo if q["qid"] not in result.questions]
            if ended in ("setup_timeout", "setup_crash"):
                for q in todo:
                    result.questions[q["qid"]] = QuestionRun(
                        q["qid"],
                        ended=ended,
                        detail=result.notes[-1]["message"] if result.notes else "",
                    )
                break
            if not done and todo:  # no progress: should not happen, but never loop forever
                for q in todo:
                    result.questions[q["qid"]] = QuestionRun(
                        q["qid"], ended="crash", detail="the worker made no progress"
                    )
                break
        return result

    def _session(self, statements, questions, time_limits, seed, result: SessionResult) -> str:
        budget = self.limits.setup_seconds + sum(time_limits[q["qid"]] for q in questions)
        lim = self.limits
        rlimits = {
            "cpu": int(budget) + 5,
            "memory": lim.memory_bytes,
            "nproc": lim.nproc,
            "fsize": lim.fsize_bytes,
            "nofile": lim.nofile,
            "core": 0,
        }
        request = {
            "statements": statements,
            "questions": questions,
            "seed": seed,
            "rlimits": rlimits,
        }
        proc, read_fd, cwd = self._start(self.level, request)
        buf = bytearray()
        current: QuestionRun | None = None
        order = [q["qid"] for q in questions]
        deadline = time.monotonic() + lim.setup_seconds
        phase_start = time.monotonic()
        ready = False
        outcome = "done"
        try:
            while True:
                timeout = deadline - time.monotonic()
                if timeout <= 0:
                    outcome = "timeout" if ready else "setup_timeout"
                    break
                r, _, _ = select.select([read_fd], [], [], min(timeout, 1.0))
                if not r:
                    continue
                chunk = os.read(read_fd, 1 << 20)
                if not chunk:
                    outcome = "crash" if ready else "setup_crash"
                    break
                buf += chunk
                broken: FrameError | None = None
                try:
                    frames = _split_frames(buf, lim.max_frame_bytes)
                except FrameError as exc:
                    frames, broken = exc.frames, exc
                finished = False
                for frame in frames:
                    kind = frame.get("t") if isinstance(frame, dict) else None
                    now = time.monotonic()
                    if kind == "ready" and not ready:
                        ready = True
                        notes = frame.get("notes")
                        result.notes = notes if isinstance(notes, list) else []
                        phase_start, deadline = now, now + time_limits[order[0]]
                        current = QuestionRun(order[0])
                    elif kind == "case" and current is not None and frame.get("q") == current.qid:
                        i = frame.get("i")
                        if isinstance(i, int) and i not in current.cases:
                            current.cases[i] = frame
                    elif kind == "qdone" and current is not None and frame.get("q") == current.qid:
                        out = frame.get("output")
                        current.output = out[:4000] if isinstance(out, str) else ""
                        current.seconds = round(now - phase_start, 3)
                        result.questions[current.qid] = current
                        remaining = [q for q in order if q not in result.questions]
                        if not remaining:
                            finished = True
                            break
                        current = QuestionRun(remaining[0])
                        phase_start, deadline = now, now + time_limits[remaining[0]]
                if broken is not None and not finished:
                    outcome = "crash" if ready else "setup_crash"
                    if current is not None:
                        current.detail = str(broken)
                    break
                if finished:
                    break
        finally:
            if outcome in ("crash", "setup_crash"):
                # let it finish dying so that its exit status says why
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(timeout=2)
            self._stop(proc, read_fd, cwd, self.level)
        if outcome in ("timeout", "crash") and current is not None:
            current.ended = outcome
            current.seconds = round(time.monotonic() - phase_start, 3)
            if outcome == "timeout":
                current.detail = f"did not finish within {time_limits[current.qid]:g} s"
            elif not current.detail:
                current.detail = _exit_detail(proc.returncode, proc.drains[1].text())  # type: ignore[attr-defined]
            result.questions[current.qid] = current
        elif outcome in ("setup_timeout", "setup_crash"):
            stderr = proc.drains[1].text()  # type: ignore[attr-defined]
            message = (
                f"running the notebook's definitions took longer than {lim.setup_seconds:g} s"
                if outcome == "setup_timeout"
                else _exit_detail(proc.returncode, stderr)
            )
            result.notes = [
                *result.notes,
                {
                    "cell": None,
                    "type": outcome,
                    "message": message,
                    "where": "",
                    "stderr": stderr[-2000:],
                },
            ]
        return outcome


MSG_BROKEN_STREAM = (
    "the worker's result stream broke off ({n} bytes announced, at most {cap} allowed): "
    "the code wrote into a file descriptor it did not open, or returned something enormous"
)


class FrameError(ValueError):
    """The result stream broke off: a frame larger than allowed, or bytes that are no
    frame (student code that wrote into the result pipe).  ``frames`` holds the
    frames decoded before it, which still count."""

    def __init__(self, message: str, frames: list[Any]):
        super().__init__(message)
        self.frames = frames


def _split_frames(buf: bytearray, cap: int) -> list[Any]:
    """Complete frames at the front of ``buf`` (removed from it), decoded with json.loads.

    Raises :class:`FrameError`, carrying the frames decoded before it, at the first
    header that announces more than ``cap`` bytes.
    """
    frames: list[Any] = []
    while len(buf) >= 4:
        (n,) = struct.unpack(">I", bytes(buf[:4]))
        if n > cap:
            raise FrameError(MSG_BROKEN_STREAM.format(n=n, cap=cap), frames)
        if len(buf) < 4 + n:
            break
        data = bytes(buf[4 : 4 + n])
        del buf[: 4 + n]
        try:
            frames.append(json.loads(data.decode("utf-8")))
        except (UnicodeDecodeError, ValueError, RecursionError):
            frames.append(None)
    return frames


def _exit_detail(returncode: int | None, stderr: str) -> str:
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


def _allocate_uid() -> tuple[int, int]:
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
        if _pids_of_uid(uid):
            os.close(fd)
            continue
        return uid, fd
    raise SandboxUnavailableError(f"no free uid in {BASE_UID}..{BASE_UID + UID_RANGE - 1}")


def _become_subreaper() -> None:
    """Orphaned descendants of workers are reparented to this process (and reaped by
    :func:`_reap`) instead of to an init that may never reap them (zombies would count
    against the next worker's process limit)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _reap() -> None:
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


def _pids_of_uid(uid: int) -> list[int]:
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


def _kill(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.kill(pid, signal.SIGKILL)
