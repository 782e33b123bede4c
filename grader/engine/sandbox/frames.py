"""The grader's end of the result pipe: length-prefixed JSON frames, bounded.

Guards the grader against what arrives on the pipe: a header announcing more than
the cap stops the stream (:class:`FrameError`, keeping the frames before it), and
a payload is only ever decoded with ``json.loads`` (bytes that are no JSON become
``None``, never an exception).  The writer is :mod:`grader.engine.worker.session`.

Every frame is charged to a :class:`FrameBudget`, one per share of a notebook (all
the workers its public, or its hidden, cases run in): its bytes, and its items
(values, counted in the bytes before they are parsed: every value after the first
of a list or an object follows a comma, every list or object opens with a
bracket).  What a share sends is held until its notebook is judged, so the budget
bounds the grader's memory for one notebook, where the per-frame and
per-question caps bound one moment.  A frame beyond the budget stops the stream
like a broken one: the question it belonged to fails with :data:`MSG_BUDGET`, the
share's later questions with it (the student's result, never the grader's).
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from typing import Any

MSG_BROKEN_STREAM = (
    "the worker's result stream broke off ({n} bytes announced, at most {cap} allowed): "
    "the code wrote into a file descriptor it did not open, or returned something enormous"
)


MSG_BUDGET = (
    "the worker sent more results for this notebook than the grader holds for one "
    "({what}; at most {limit}): return only what the question asks for"
)


@dataclass
class FrameBudget:
    """Bytes and items one share of a notebook may send in all (the reference's largest
    share sends about a tenth of each: ``grader/README.md``, "The grader's budget")."""

    max_bytes: int = 32 * 2**20
    #: a run the grader stops at its 100,000-step cap sends about 3.1 million values:
    #: the grader's own stop must fit, so that it is what the student reads
    max_items: int = 4_000_000
    bytes: int = 0
    items: int = 0
    exceeded: str = ""  #: why the budget ran out (then every later frame is refused)

    def charge(self, data: bytes) -> None:
        """Count ``data`` (one frame's payload); :class:`FrameError` beyond the budget."""
        self.bytes += len(data)
        self.items += data.count(b",") + data.count(b"[") + data.count(b"{")
        if not self.exceeded and self.bytes > self.max_bytes:
            mb = self.max_bytes // 2**20
            self.exceeded = MSG_BUDGET.format(what=f"{self.bytes // 2**20} MB", limit=f"{mb} MB")
        elif not self.exceeded and self.items > self.max_items:
            what, limit = f"{self.items:,} values", f"{self.max_items:,}"
            self.exceeded = MSG_BUDGET.format(what=what, limit=limit)
        if self.exceeded:
            raise FrameError(self.exceeded, [])

    def mark(self) -> tuple[int, int]:
        """What has been charged so far (to :meth:`refund` to, when a question starts)."""
        return self.bytes, self.items

    def refund(self, mark: tuple[int, int]) -> None:
        """Forget what was charged since ``mark``: the question that ran the budget out
        is dropped whole (its frames are not kept), so the share's later questions,
        run by a new worker, still have what the earlier ones left."""
        self.bytes, self.items = mark
        self.exceeded = ""


class FrameError(ValueError):
    """The result stream broke off: a frame larger than allowed, or bytes that are no
    frame (student code that wrote into the result pipe).  ``frames`` holds the
    frames decoded before it, which still count."""

    def __init__(self, message: str, frames: list[Any]):
        super().__init__(message)
        self.frames = frames


def split_frames(buf: bytearray, cap: int, budget: FrameBudget | None = None) -> list[Any]:
    """Complete frames at the front of ``buf`` (removed from it), decoded with json.loads.

    Raises :class:`FrameError`, carrying the frames decoded before it, at the first
    header that announces more than ``cap`` bytes, or at the first frame beyond
    ``budget`` (charged before it is parsed).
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
        if budget is not None:
            try:
                budget.charge(data)
            except FrameError as exc:
                raise FrameError(str(exc), frames) from None
        try:
            frames.append(json.loads(data.decode("utf-8")))
        except (UnicodeDecodeError, ValueError, RecursionError):
            frames.append(None)
    return frames
