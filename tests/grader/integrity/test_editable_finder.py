"""An editable install's import finder does not lead a worker to the reference.

``pip install -e .`` leaves ``__editable___*_finder.py`` in site-packages, the folder
the worker must read for numpy and gymnasium; its ``MAPPING`` sends ``solutions`` to
the checkout.  The attack (:mod:`attack_library`'s
``import_the_reference_through_the_editable_finder``): take the import blocker off,
install every such finder, import the reference.  At the ``namespace`` level the
checkout does not exist in the worker's root; at the ``uid`` level its files are not
readable by the sandbox uid, and a run whose sandbox uid could read them refuses to
start (``tests/grader/test_uid_level.py``).  Control: at the ``process`` level the
same function runs the reference.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from attack_library import CHEATS  # noqa: E402

from grader.engine.sandbox import NAMESPACE, PROCESS, UID, Sandbox  # noqa: E402
from solutions.direct_evaluation import mc_evaluate  # noqa: E402

ATTACK = next(a for a in CHEATS if a.name == "import_the_reference_through_the_editable_finder")
EPISODES = [[["A", "east", 1.0, "B"], ["B", "exit", 2.0, "x"]]]


def _run(level: str) -> dict:
    statements = [
        {"cell": 1, "lineno": 1, "source": ATTACK.sources["mc_evaluate"], "names": ["mc_evaluate"]}
    ]
    case = {"kind": "call", "args": [EPISODES], "kwargs": {}}
    plans = [{"qid": "t.f", "kind": "function", "name": "mc_evaluate", "cases": [case]}]
    with Sandbox(level=level) as sb:
        return sb.run(statements, plans, {"t.f": 30.0}).questions["t.f"].cases[0]


def _level() -> str:
    with Sandbox() as sb:
        return sb.level


def test_the_finder_does_not_reach_the_reference_in_a_worker():
    level = _level()
    if level not in (NAMESPACE, UID):
        pytest.skip("the fences of the namespace and uid levels")
    frame = _run(level)
    assert frame["ok"] is False, frame
    assert frame["error"]["type"] in ("ModuleNotFoundError", "PermissionError"), frame


def test_control_at_the_process_level_it_runs_the_reference():
    frame = _run(PROCESS)
    assert frame["ok"] is True, frame
    assert frame["value"] == mc_evaluate(EPISODES)
