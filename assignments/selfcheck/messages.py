"""The self-checks' message templates, as constants (the tests render and assert them).

Plain text only: the report is read in a notebook, in a terminal and in a CI log.
"""

from __future__ import annotations

# ----------------------------------------------------------------- one line per question
#: ``{qid} ....... STATUS (detail)``; the dots pad the id to :data:`LINE_WIDTH`.
LINE = "{qid} {dots} {status}{detail}"
LINE_WIDTH = 52

PASS = "PASS"
FAIL = "FAIL"
NOT_ATTEMPTED = "NOT ATTEMPTED"
MISSING = "MISSING"
FORM_OK = "FORM OK"
BLOCKED = "NOT CHECKED"

DETAIL_CASES = " ({passed}/{total} public cases)"
DETAIL_NOT_ATTEMPTED = " (the stub still raises NotImplementedError)"
DETAIL_ANSWER_NONE = " ({name} is still None)"
DETAIL_FIX_FIRST = (
    " (it calls {callee}, which fails its self-check ({qid}): fix {callee} first. "
    "Each function is graded on its own: a mistake in {callee} costs points only in {callee})"
)
DETAIL_FORM_OK = " ({name} = {value}; the grader checks the value)"
DETAIL_MISSING = " (no {what} named {name!r} in this notebook{suggestion})"
SUGGESTION = "; did you mean {names}?"
DID_YOU_MEAN = " Did you mean {names}?"

SUMMARY = "{topic}: {passed} passed, {failed} failed, {not_attempted} not attempted"
SUMMARY_ALL_PASSED = "All public self-checks of {topic} pass. The grader runs more cases."

# --------------------------------------------------------------------- one failing case
CASE_FAILED = "  x {case}"
CASE_INPUT = "      input:    {call}"
CASE_EXPECTED = "      expected: {expected}"
CASE_GOT = "      got:      {got}"
CASE_WHERE = "      differs:  {where}"
CASE_CAUSE = "      cause:    {cause}"
CASE_HINT = "      hint:     {hint}"
CASE_LEGEND = "                ({legend})"

#: what a recognised mistake means (``Cause.means``)
CAUSE = "this looks like {means}"

#: ``where`` for a value that differs: ``V['C']: expected 4.0, got 9.0``.
WHERE_VALUE = "{path}: expected {expected}, got {got}"
WHERE_MORE = " ({n} more difference{s})"
WHERE_TYPE = "{path}: expected {expected_type}, got {got_type}"
WHERE_SHAPE = "{path}: expected shape {expected}, got shape {got}"
WHERE_LENGTH = "{path}: expected length {expected}, got length {got}"
WHERE_STEP = "step {step} ({step_input}) is the first where your result differs; {where}"

ERROR_RAISED = "your function raised {error}"
ERROR_AT = " (in {where})"
ERROR_TIMEOUT = (
    "no result after {seconds:g} s; the grader allows {limit:g} s for all its cases of this "
    "question. Look for a loop that never ends (an episode that never terminates?)"
)
NOT_RUN = " (so the other {n} case{s} did not run)"
ERROR_UNUSABLE = "could not use your function's result: {error}"
ERROR_NOT_IMPLEMENTED_INSIDE = (
    "your function called {qid}, which is not implemented yet; implement that one first"
)

ANSWER_NOT_A_NUMBER = "{name} must be a number (int or float), got {value!r} of type {type}"
ANSWER_NOT_FINITE = "{name} must be a finite number, got {value!r}"
ANSWER_HINT = "write the number you worked out, e.g. {name} = 0.5"
DETAIL_ANSWER_RIGHT = " ({name} = {value}: right, to within {tol:g})"
ANSWER_EXPECTED = "the number the lecture's data gives, to within {tol:g}"
ANSWER_WRONG = (
    "{name} is not within {tol:g} of the grader's value (your number, rounded to "
    "{decimals} decimals, is compared with a salted hash of every value the grader "
    "accepts; the value itself is stored nowhere)"
)
ANSWER_WRONG_HINT = (
    "work it out again from the data the question names, step by step; two decimals "
    "are enough, and a fraction such as 3/4 may be written as 0.75"
)

UNKNOWN_TARGET = "check({target!r}): there is no question or topic {target!r}.{suggestion}"
NO_TOPIC = (
    "check(): cannot tell which notebook this is; name a topic or question, "
    "e.g. check('bandits') or check('bandits.epsilon_greedy')"
)

SKIPPED = (
    "(skipped: this cell needs {name}, which is not implemented yet -- question {qid}. "
    "Run the cell again once it is.)"
)

# how to leave an input alone, for the type at hand (shared with the grader's messages)
HINT_COPY_DICT = "copy it first, e.g. {name} = dict({name})"
HINT_COPY_ARRAY = "copy it first, e.g. {name} = {name}.copy()"
HINT_COPY_EPISODES = (
    "never assign into the episodes passed in: keep what you compute (the returns G_t) "
    "in lists or dicts of your own, or copy first: episodes = [list(ep) for ep in episodes]"
)
