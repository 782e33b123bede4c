"""The grader's exceptions: one root, one subclass per failure a teacher can fix.

Problems with a *student's* submission are never exceptions: they become a
question status (``not_gradable``, ``error``, ...) with a message in the
gradebook, and grading goes on.  These exceptions are for the teacher's side:
a wrong path, an unknown question id, an output folder that cannot be written.
The command line prints their message (which says what to do) and exits with
status 2.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class GraderError(Exception):
    """Root of every error the grader reports to the teacher."""


def did_you_mean(word: str, choices: Iterable[str], n: int = 3) -> str:
    """``" Did you mean 'x'?"`` for close matches of ``word`` (empty if none)."""
    close = difflib.get_close_matches(word, list(choices), n=n, cutoff=0.5)
    if not close:
        return ""
    return " Did you mean " + " or ".join(repr(c) for c in close) + "?"


class UnknownQuestionIdError(GraderError):
    """``--only`` named a question id that does not exist."""

    def __init__(self, qid: str, known: Iterable[str]):
        known = list(known)
        super().__init__(
            f"unknown question id {qid!r}.{did_you_mean(qid, known)} "
            "Question ids are <topic>.<name>, e.g. 'bandits.epsilon_greedy'; "
            "`python -m grader questions` lists them."
        )
        self.qid = qid


class SubmissionsNotFoundError(GraderError):
    """The submissions folder does not exist or holds no submissions."""


class OutputFolderError(GraderError):
    """The output folder cannot be created or written."""


class SandboxUnavailableError(GraderError):
    """Not even the plainest sandbox (a subprocess of this Python) could be started."""


class GradescopeLayoutError(GraderError):
    """``gradescope run`` did not find Gradescope's ``/autograder`` layout."""


class CanaryError(GraderError):
    """The canary (a trivial plan run in the sandbox before grading) failed at the
    chosen isolation level: nothing was graded, no student was charged."""


class IsolationFallbackError(GraderError):
    """Only the ``process`` level works here and it was not asked for explicitly."""


class PathArgumentError(GraderError):
    """A path given on the command line does not exist, is a file, or is not empty."""


class ReleaseError(GraderError):
    """The student bundle could not be written (it would overwrite, or failed its audit)."""


class ReadableSubmissionsError(GraderError):
    """At the ``uid`` level the submissions folder must not be readable by other users."""


class ReadableGraderFilesError(GraderError):
    """At the ``uid`` level the reference, the grader, its cache and the course secret
    must not be readable by other users."""


class NotGradedError(GraderError):
    """A command that reads a graded class was given a folder that holds none."""
