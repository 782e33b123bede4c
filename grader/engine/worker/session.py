"""The worker's session: the student's statements, then every case, sent as frames.

Guards the channel back to the grader: the student's stdout and stderr go to
bounded sinks (never to the result pipe), resource limits are set before any
student code runs, the statements run one by one so that one failing cell does
not hide the others, and every result leaves as one length-prefixed JSON frame
(:class:`_Frames`) on the descriptor the grader named.
"""

from __future__ import annotations

import contextlib
import io
import json
import linecache
import os
import struct
import sys
import time
import types

from . import seccomp
from .encoding import _JSON_DUMPS, DEFAULT_LIMITS
from .plans import describe_exception, run_plan
from .standins import JUPYTER_BUILTINS, _Blocker, _InertFinder

PROTOCOL = 1


class _Sink(io.TextIOBase):
    """Bounded stand-in for stdout/stderr: keeps the first ``cap`` characters."""

    def __init__(self, cap: int):
        self.cap = cap
        self.parts: list[str] = []
        self.size = 0

    def writable(self) -> bool:
        return True

    def write(self, s) -> int:
        s = str(s)
        if self.size < self.cap:
            self.parts.append(s[: self.cap - self.size])
        self.size += len(s)
        return len(s)

    def take(self) -> str:
        text = "".join(self.parts)
        if self.size > self.cap:
            text += f"\n... ({self.size - self.cap} more characters not shown)"
        self.parts, self.size = [], 0
        return text


class _Frames:
    def __init__(self, fd: int):
        self.fd = fd

    def send(self, obj: dict) -> None:
        data = _JSON_DUMPS(obj, allow_nan=False, separators=(",", ":")).encode()
        payload = struct.pack(">I", len(data)) + data
        view = memoryview(payload)
        while view:
            n = os.write(self.fd, view)
            view = view[n:]


def _set_limits(limits: dict) -> None:
    import resource

    for name, key in (
        ("RLIMIT_CPU", "cpu"),
        ("RLIMIT_AS", "memory"),
        ("RLIMIT_NPROC", "nproc"),
        ("RLIMIT_FSIZE", "fsize"),
        ("RLIMIT_NOFILE", "nofile"),
        ("RLIMIT_CORE", "core"),
    ):
        value = limits.get(key)
        if value is None or not hasattr(resource, name):
            continue
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(getattr(resource, name), (int(value), int(value)))


#: Imported by notebooks only to plot: inside the worker they are inert stand-ins, so a
#: notebook pays nothing for them (plot cells are not run; a graded function that
#: plots anyway gets objects that accept every call and do nothing).
#: wall clock for one kept statement, and for all of them (under the grader's own
#: deadline for the definitions, so a slow statement is named, not the whole notebook)
STATEMENT_SECONDS = 5.0
STATEMENTS_SECONDS = 15.0
MSG_TIME_SHARE = "took longer than its time share of {share:g} s; it was stopped"
MSG_NO_TIME_LEFT = "not run: the statements before it used up their {total:g} s"


class TimeShareExceeded(BaseException):
    """A kept statement ran past its time share (a BaseException: ``except Exception``
    in the student's code does not swallow it)."""


@contextlib.contextmanager
def _time_share(seconds: float):
    import signal

    def stop(_signum, _frame):
        raise TimeShareExceeded

    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, max(seconds, 0.01))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _exec_statements(statements: list, module: types.ModuleType) -> list:
    """Run the extracted statements in notebook order, each on its own.

    Annotations are not evaluated (``from __future__ import annotations``), so a
    ``-> np.ndarray`` does not need numpy imported first.  A statement that fails with
    a NameError is tried again after the others (cells run out of order), unless a
    later statement binding the same names succeeded meanwhile (the last definition
    in the notebook wins, as when the cells are run top to bottom).
    """
    import __future__

    flags = __future__.annotations.compiler_flag
    compiled = []
    for st in statements:
        filename = f"<cell {st['cell']}>"
        source = st["source"]
        lines = [line + "\n" for line in source.splitlines()]
        offset = int(st.get("lineno", 1)) - 1
        cached = linecache.cache.get(filename)
        all_lines = list(cached[2]) if cached else []
        if len(all_lines) < offset + len(lines):
            all_lines += ["\n"] * (offset + len(lines) - len(all_lines))
        all_lines[offset : offset + len(lines)] = lines
        linecache.cache[filename] = (len("".join(all_lines)), None, all_lines, filename)
        try:
            code = compile("\n" * offset + source, filename, "exec", flags=flags, dont_inherit=True)
        except BaseException as exc:  # noqa: BLE001
            code = exc
        compiled.append((st, code))
    failed: dict[int, dict] = {}
    done: list[int] = []
    todo = list(range(len(compiled)))
    budget_end = time.monotonic() + STATEMENTS_SECONDS
    for _attempt in range(3):
        retry = []
        for i in todo:
            st, code = compiled[i]
            names = set(st.get("names") or ())
            if names and any(
                j > i and names & set(compiled[j][0].get("names") or ()) for j in done
            ):
                failed.pop(i, None)  # superseded by a later definition
                continue
            if isinstance(code, BaseException):
                failed[i] = describe_exception(code)
                continue
            share = min(STATEMENT_SECONDS, budget_end - time.monotonic())
            if share <= 0:
                failed[i] = {
                    "type": TimeShareExceeded.__name__,
                    "message": MSG_NO_TIME_LEFT.format(total=STATEMENTS_SECONDS),
                    "where": "",
                }
                continue
            try:
                with _time_share(share):
                    exec(code, module.__dict__)  # noqa: S102 -- this is the sandbox
                done.append(i)
                failed.pop(i, None)
            except TimeShareExceeded:
                failed[i] = {
                    "type": TimeShareExceeded.__name__,
                    "message": MSG_TIME_SHARE.format(share=round(share, 1)),
                    "where": "",
                }
            except NameError as exc:
                failed[i] = describe_exception(exc)
                retry.append(i)
            except BaseException as exc:  # noqa: BLE001
                failed[i] = describe_exception(exc)
        if not retry or len(retry) == len(todo):
            break
        todo = retry
    return [
        {"cell": compiled[i][0]["cell"], "lineno": compiled[i][0].get("lineno", 1), **info}
        for i, info in sorted(failed.items())
    ]


def serve(request: dict, frames: _Frames) -> None:
    """Run the student's statements, then every case of every question, sending frames."""
    limits = {**DEFAULT_LIMITS, **request.get("limits", {})}
    import random

    import numpy as np

    import assignments  # noqa: F401

    from . import tables

    tables.bind()  # numpy's names, before any student code can patch them
    seed = int(request.get("seed", 0))
    random.seed(seed)
    # the legacy global state, so that grading is deterministic even if a student uses it
    np.random.seed(seed % 2**32)  # noqa: NPY002
    module = types.ModuleType("__main__")
    module.__dict__["__builtins__"] = __builtins__
    module.__dict__.update(JUPYTER_BUILTINS)  # as a kernel has them: display, get_ipython
    sys.modules["__main__"] = module
    sink = _Sink(limits["max_output_chars"])
    frames.send({"t": "started"})  # the worker runs: anything after this is the student's
    sys.stdout = sys.stderr = sink
    notes = _exec_statements(request.get("statements", []), module)
    frames.send({"t": "ready", "notes": notes, "output": sink.take()})
    for q in request.get("questions", []):
        fn = None
        if q["kind"] == "function":
            fn = module.__dict__.get(q["name"])
        for i, plan in enumerate(q["cases"]):
            start = time.perf_counter()
            if q["kind"] == "function" and not callable(fn):
                out = {
                    "ok": False,
                    "value": None,
                    "error": {
                        "type": "NameError",
                        "where": "",
                        "message": f"no function named {q['name']!r} after running the notebook",
                    },
                }
            else:
                out = run_plan(fn, plan, limits, module.__dict__)
            out.update(t="case", q=q["qid"], i=i, secs=round(time.perf_counter() - start, 4))
            try:
                frames.send(out)
            except (TypeError, ValueError) as exc:  # defensive: must never happen
                frames.send(
                    {
                        "t": "case",
                        "q": q["qid"],
                        "i": i,
                        "ok": False,
                        "value": None,
                        "error": {"type": "EncodingError", "message": str(exc)[:200], "where": ""},
                    }
                )
        frames.send({"t": "qdone", "q": q["qid"], "output": sink.take()})
    frames.send({"t": "bye"})


def main(argv: list[str]) -> int:
    fd = int(argv[argv.index("--fd") + 1])
    raw = sys.stdin.buffer.read()
    request = json.loads(raw.decode("utf-8"))
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    if request.get("sys_path"):
        sys.path[:] = list(request["sys_path"])
    if request.get("block_imports", True):
        sys.meta_path.insert(0, _Blocker())
    if request.get("inert_plotting", True):
        sys.meta_path.insert(0, _InertFinder())
    if request.get("cwd"):
        os.chdir(request["cwd"])
    _set_limits(request.get("rlimits", {}))
    filtered = seccomp.install() if request.get("seccomp", True) else False
    frames = _Frames(fd)
    if request.get("probe"):
        import numpy  # noqa: F401

        import assignments  # noqa: F401

        frames.send(
            {
                "t": "probe",
                "uid": os.getuid(),
                "pid": os.getpid(),
                "cwd": os.getcwd(),
                "path": sys.path,
                "seccomp": filtered,
            }
        )
        return 0
    serve(request, frames)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
