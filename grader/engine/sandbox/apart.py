"""Two workers per notebook: the public cases in one, the hidden cases in another.

Guards the hidden inputs and the reproducibility gates: the worker whose output
the student sees (``P``, the statements and the public cases) never holds a hidden
plan, and the worker that holds them (``H``) reports nothing but values; the two
calls of a gate run one in each, so no memo inside one process passes a gate.  The
two share nothing writable: at the ``namespace`` level each has its own root,
``/tmp``, ``/dev/shm`` and working directory (tmpfs in its own mount namespace) and
its own uid, and they run at the same time; at the ``uid`` level they run one after
the other as the same uid, each with private ``/tmp``, ``/var/tmp``, ``/dev/shm`` and
``/run/lock`` where a mount namespace can be had (:func:`.jail.uid_command`), the uid's
files in the machine's swept in between (:meth:`Sandbox._kill`); at the ``process``
level (no isolation claimed) they run at the same time.  Two workers running at the same time could
still talk through what the machine shares: file locks and watches on the read-only
binds are refused by the seccomp filter, but the load they put on the CPUs and on
memory, seen in their own speed and in ``/proc``'s global counters, is a slow
channel from ``H`` to ``P``; ``RLGRADER_HIDDEN_AFTER_PUBLIC=1`` (:data:`SEQUENTIAL_ENV`)
closes it by running them one after the other at every level, at about twice a
notebook's wall time.

A third share, the echo (``E``: some hidden cases again, some with moved seeds, for
the reproducibility gates, :mod:`grader.engine.shares`), is as hidden as ``H``: it
runs after ``P`` as ``P``'s uid (beside ``H`` at ``namespace``), after ``H`` where the
shares run one after the other.
"""

from __future__ import annotations

import os
import threading
from typing import Any

from grader.engine.sandbox.deadlines import run_session
from grader.engine.sandbox.records import QuestionRun, SessionResult, WorkerStartError

#: set to 1: the hidden share starts only once the public one has ended, at every level
#: (no timing channel between the two: about twice the wall time of a notebook)
SEQUENTIAL_ENV = "RLGRADER_HIDDEN_AFTER_PUBLIC"


def one_after_the_other() -> bool:
    return os.environ.get(SEQUENTIAL_ENV, "0") == "1"


#: how long the public worker's thread waits for the hidden one after an interruption
JOIN_SECONDS = 30.0


class Share:
    """The workers one share has started, and whether it must start no more."""

    def __init__(self, on_first: Any = None) -> None:
        self.stopped = False
        self.procs: list = []
        self.on_first = on_first  #: called once, after the first worker started

    def start(self, sandbox: Any, request: dict, uid: int | None):
        if self.stopped:
            raise WorkerStartError("the other worker of this notebook failed")
        args = (sandbox.level, request) if uid is None else (sandbox.level, request, uid)
        started = sandbox._start(*args)  # noqa: SLF001
        self.procs.append(started[0])
        if self.on_first is not None:
            on_first, self.on_first = self.on_first, None
            on_first()
        return started

    def stop(self, sandbox: Any) -> None:
        """No more workers; kill the live one (its owner still closes its pipe)."""
        self.stopped = True
        for proc in self.procs:
            sandbox._kill(proc, sandbox.level)  # noqa: SLF001 -- idempotent


def run_share(
    sandbox: Any,
    statements: list[dict],
    questions: list[dict],
    time_limits: dict[str, float],
    seed: int,
    uid: int | None,
    share: Share | None = None,
) -> SessionResult:
    """``questions`` against ``statements`` in as many fresh workers as it takes: a
    question that times out or crashes keeps what came back, the rest run again."""
    share = share or Share()
    result = SessionResult(questions={})
    todo = list(questions)
    while todo and not (sandbox.halted or share.stopped):
        result.workers += 1
        ended = run_session(
            lambda request: share.start(sandbox, request, uid),
            lambda proc, fd, cwd: sandbox._stop(proc, fd, cwd, sandbox.level),  # noqa: SLF001
            sandbox.limits,
            statements,
            todo,
            time_limits,
            seed,
            result,
        )
        done = [q for q in todo if q["qid"] in result.questions]
        todo = [q for q in todo if q["qid"] not in result.questions]
        if result.budget.exceeded:  # ran out before any question (a question refunds its own)
            for q in todo:
                result.questions[q["qid"]] = QuestionRun(
                    q["qid"], ended="crash", detail=result.budget.exceeded
                )
            break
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


def run_apart(
    sandbox: Any,
    statements: list[dict],
    public: list[dict],
    hidden: list[dict],
    time_limits: dict[str, float],
    seed: int,
    echo: list[dict] | None = None,
) -> tuple[SessionResult, ...]:
    """The public share and the hidden share, each in workers of its own (see the
    module docstring for what they share at each level); ``(P, H)``, or ``(P, H, E)``
    when ``echo`` (a list, maybe empty) is given."""

    def echo_of() -> tuple[SessionResult, ...]:
        if echo is None:
            return ()
        if not echo:
            return (SessionResult({}),)
        return (run_share(sandbox, statements, echo, time_limits, seed, None),)

    if not hidden:
        p = run_share(sandbox, statements, public, time_limits, seed, None)
        return (p, SessionResult({}), *echo_of())
    if sandbox.level == "uid" or one_after_the_other():  # see the module docstring
        p = run_share(sandbox, statements, public, time_limits, seed, None)
        uid = sandbox.hidden_uid if sandbox.level == "namespace" else None
        h = run_share(sandbox, statements, hidden, time_limits, seed, uid)
        return (p, h, *echo_of())
    uid = sandbox.hidden_uid if sandbox.level == "namespace" else None
    box: dict[str, Any] = {}
    share = Share()

    def hidden_share() -> None:
        try:
            box["result"] = run_share(sandbox, statements, hidden, time_limits, seed, uid, share)
        except BaseException as exc:  # noqa: BLE001 -- handed to the calling thread
            box["error"] = exc

    thread = threading.Thread(target=hidden_share, name="rlgrader-hidden", daemon=True)
    # H starts once P's worker has (a worker that cannot start is then always P's,
    # and no H runs for a notebook whose P could not)
    try:
        p = run_share(sandbox, statements, public, time_limits, seed, None, Share(thread.start))
        if thread.ident is None:
            thread.start()
        e = echo_of()  # as P's uid, P's worker gone; beside H
    except BaseException:
        share.stop(sandbox)  # the hidden worker is killed, its thread ends
        if thread.ident is not None:
            thread.join(JOIN_SECONDS)
        raise
    thread.join()
    if "error" in box:
        raise box["error"]
    return (p, box["result"], *e)
