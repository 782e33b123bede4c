"""The student notebooks: valid, built from their sources, a raising stub per graded
function with the reference's signature, and they run top to bottom in a real kernel --
with the reference every self-check passes and every sanity line says "ok", with a
differently written correct set (copies instead of in-place updates, loops) no error and
no "CHECK" line either, with the stubs every self-check says "not attempted"."""

from __future__ import annotations

import ast
import importlib
import inspect
import re

import nbformat
import pytest

from assignments.questions import NOTEBOOKS, questions_for
from assignments.selfcheck import messages as msg
from grader.authoring.fill import ANSWER_TAG, is_answer_cell
from grader.authoring.notebooks import NOTEBOOK_DIR, render

TOPICS = list(NOTEBOOKS)
VERDICT = re.compile(
    r"^(?P<qid>[a-z_]+\.[A-Za-z0-9_]+) \.{3,} (?P<status>PASS|FAIL|NOT ATTEMPTED|MISSING|NOT CHECKED|FORM OK)\b"
)
SANITY = re.compile(r"^(ok|CHECK): ")
#: Self-check verdicts that the GOOD variants of tests/grader/fixtures/variants.py earn
#: although the grader gives them full marks: none.  Resolved: q_learning_exploration
#: (the visit counted after the target is accepted by both, ``Expect.also``),
#: epsilon_schedule (the grader judges decay_steps <= 0 too, and the variant follows the
#: rule), sarsa (the public runs are one list; the self-check no longer judges the
#: greedy return the grader does not judge).
KNOWN_SELFCHECK_DISAGREEMENTS: set[tuple[str, str]] = set()


def _checked(nb) -> set[str]:
    """The questions a notebook's self-checks report: its own, and the functions pasted
    into it from earlier notebooks (checked where they are pasted)."""
    topic = nb.metadata["rlcourse"]["topic"]
    borrowed = nb.metadata["rlcourse"].get("borrowed", {})
    return {q.id for q in questions_for(topic)} | set(borrowed.values())


def _cells(nb, tag):
    return [c for c in nb.cells if c.cell_type == "code" and tag in c.metadata.get("tags", [])]


def _functions(source: str) -> dict[str, ast.FunctionDef]:
    return {n.name: n for n in ast.parse(source).body if isinstance(n, ast.FunctionDef)}


def _stdout(nb) -> list[str]:
    lines = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            if out.output_type == "stream" and out.name == "stdout":
                lines.extend(out.text.splitlines())
    return lines


def _errors(nb) -> list[str]:
    return [
        f"{o.ename}: {o.evalue}"
        for c in nb.cells
        for o in c.get("outputs", [])
        if o.output_type == "error"
    ]


def _sanity(nb) -> list[str]:
    return [line for line in _stdout(nb) if SANITY.match(line)]


def _images(nb) -> int:
    return sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))


def _verdicts(nb) -> list[tuple[str, str]]:
    return [(m["qid"], m["status"]) for line in _stdout(nb) if (m := VERDICT.match(line))]


# ----------------------------------------------------------------------- static checks
@pytest.mark.parametrize("topic", TOPICS)
def test_checked_in_notebook_is_a_fresh_build_without_outputs(topic):
    path = NOTEBOOK_DIR / NOTEBOOKS[topic]
    assert path.read_text(encoding="utf-8") == render(topic), (
        f"{path} is stale: run python -m grader build-notebooks"
    )
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.nbformat == 4 and nb.nbformat_minor >= 5
    meta = dict(nb.metadata["rlcourse"])
    borrowed = meta.pop("borrowed", {})
    assert meta == {"topic": topic, "version": 1}
    assert all(qid.split(".")[0] != topic for qid in borrowed.values())
    assert nb.metadata["kernelspec"]["name"] == "python3"
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.mark.parametrize("topic", TOPICS)
def test_every_graded_function_has_one_raising_stub(built, topic):
    nb = built[topic]
    answer_sources = [c.source for c in nb.cells if is_answer_cell(c)]
    for q in questions_for(topic):
        if q.kind != "function":
            continue
        defining = [src for src in answer_sources if q.name in _functions(src)]
        assert len(defining) == 1, f"{q.id}: defined in {len(defining)} answer cells"
        node = _functions(defining[0])[q.name]
        last = node.body[-1]
        assert isinstance(last, ast.Raise), f"{q.id}: the stub must end with raise"
        call = last.exc
        assert isinstance(call, ast.Call) and getattr(call.func, "id", "") == "NotImplementedError"
        message = call.args[0].value
        assert message.startswith(f"{q.id}:"), message
        docstring = ast.get_docstring(node)
        assert docstring and f"allows {q.time_limit:g} s" in docstring, f"{q.id}: no time limit"
        assert len(node.body) == 2, f"{q.id}: a stub is a docstring and a raise"


@pytest.mark.parametrize("topic", TOPICS)
def test_stub_signatures_are_the_references(built, topic):
    nb = built[topic]
    namespace: dict = {}
    for cell in _cells(nb, "setup"):
        exec(compile(cell.source, f"<{topic} setup>", "exec"), namespace)
    for cell in nb.cells:
        if is_answer_cell(cell):
            exec(compile(cell.source, f"<{topic} answer>", "exec"), namespace)
    borrowed = nb.metadata["rlcourse"].get("borrowed", {})
    wanted = [(q.topic, q.name) for q in questions_for(topic) if q.kind == "function"]
    wanted += [tuple(qid.split(".", 1)) for qid in borrowed.values()]
    for module_name, name in wanted:
        reference = getattr(importlib.import_module(f"solutions.{module_name}"), name)
        ref_sig, stub_sig = inspect.signature(reference), inspect.signature(namespace[name])
        assert list(ref_sig.parameters) == list(stub_sig.parameters), name
        for p, s in zip(ref_sig.parameters.values(), stub_sig.parameters.values(), strict=True):
            assert (p.kind, p.default) == (s.kind, s.default), f"{name}({p.name})"
    # annotations (strings in the reference, objects in the notebook): compare their text
    for cell in nb.cells:
        if not is_answer_cell(cell):
            continue
        for name, node in _functions(cell.source).items():
            module = next((m for m, n in wanted if n == name), None)
            if module is None:
                continue
            ref_node = _functions(
                inspect.getsource(getattr(importlib.import_module(f"solutions.{module}"), name))
            )[name]
            assert ast.unparse(node.args) == ast.unparse(ref_node.args), name
            assert ast.unparse(node.returns or ast.Constant(None)) == ast.unparse(
                ref_node.returns or ast.Constant(None)
            ), name


@pytest.mark.parametrize("topic", TOPICS)
def test_answer_variables_are_none_in_answer_cells(built, topic):
    nb = built[topic]
    answer_lines = [line for c in nb.cells if is_answer_cell(c) for line in c.source.splitlines()]
    for q in questions_for(topic):
        if q.kind == "answer":
            assert f"{q.name} = None  # your number" in answer_lines, q.id


@pytest.mark.parametrize("topic", TOPICS)
def test_setup_cell_imports_what_the_reference_needs(built, topic):
    setup = _cells(built[topic], "setup")
    assert len(setup) == 1 and not is_answer_cell(setup[0])
    namespace: dict = {}
    exec(compile(setup[0].source, "<setup>", "exec"), namespace)
    module = importlib.import_module(f"solutions.{topic}")
    for node in ast.parse(inspect.getsource(module)).body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            if isinstance(node, ast.ImportFrom) and node.module in ("__future__",):
                continue
            for alias in node.names:
                if isinstance(node, ast.ImportFrom) and node.module.startswith("solutions"):
                    continue  # borrowed functions have their own answer cell
                assert (alias.asname or alias.name.split(".")[0]) in namespace, alias.name


@pytest.mark.parametrize("topic", TOPICS)
def test_every_experiment_on_student_code_ends_with_a_sanity_line(built, topic):
    for i, cell in enumerate(built[topic].cells):
        tags = cell.metadata.get("tags", [])
        runs_student_code = "skip_if_not_implemented()" in cell.source
        if cell.cell_type == "code" and "experiment" in tags and runs_student_code:
            assert "sanity(" in cell.source, f"{topic} cell {i}: no sanity line"


QUESTION = re.compile(r"\*\*(Think about it|Try it)\*\*")


@pytest.mark.parametrize("topic", TOPICS)
def test_every_think_about_it_has_a_collapsed_worked_answer(built, topic):
    cells = built[topic].cells
    asked = 0
    for i, cell in enumerate(cells):
        match = QUESTION.search(cell.source) if cell.cell_type == "markdown" else None
        if match:
            asked += 1
            after = cell.source[match.end() :] + "".join(c.source for c in cells[i + 1 : i + 2])
            assert "<details>" in after and "<summary>Worked answer" in after, (
                f"{topic} cell {i}: a question without a worked answer after it"
            )
    assert asked or topic == "td_learning", f"{topic}: no question to think about"


def test_answer_tag_is_the_graders():
    assert ANSWER_TAG == "answer"


# -------------------------------------------------------------------- executed notebooks
@pytest.mark.slow
@pytest.mark.parametrize("topic", TOPICS)
def test_runs_with_the_reference_and_every_self_check_passes(executed, topic):
    run = executed[(topic, "reference")]
    assert run.returncode == 0 and not _errors(run.nb), (_errors(run.nb), run.stderr)
    verdicts = _verdicts(run.nb)
    assert {qid for qid, _ in verdicts} == _checked(run.nb)
    bad = [(qid, status) for qid, status in verdicts if status not in ("PASS", "FORM OK")]
    assert not bad, bad
    assert msg.SUMMARY_ALL_PASSED.format(topic=topic) in _stdout(run.nb)
    assert not any(line.startswith("(skipped") for line in _stdout(run.nb))
    assert _images(run.nb) >= 2, f"{topic}: only {_images(run.nb)} figures"
    sanity = _sanity(run.nb)
    assert sanity and all(line.startswith("ok: ") for line in sanity), sanity


@pytest.mark.slow
@pytest.mark.parametrize("topic", TOPICS)
def test_runs_with_differently_written_correct_functions(executed, topic):
    """Copies instead of in-place updates, lists for arrays, loops, other random draws:
    every cell runs, every figure is drawn, every sanity line says ok."""
    run = executed[(topic, "variants")]
    assert run.returncode == 0 and not _errors(run.nb), (_errors(run.nb), run.stderr)
    reference = executed[(topic, "reference")]
    assert _images(run.nb) == _images(reference.nb)
    sanity = _sanity(run.nb)
    assert len(sanity) == len(_sanity(reference.nb))
    assert all(line.startswith("ok: ") for line in sanity), sanity
    verdicts = _verdicts(run.nb)
    assert {qid for qid, _ in verdicts} == _checked(run.nb)
    odd = {(qid, status) for qid, status in verdicts if status not in ("PASS", "FORM OK")}
    assert odd <= KNOWN_SELFCHECK_DISAGREEMENTS, odd
    assert not any(line.startswith("(skipped") for line in _stdout(run.nb))


@pytest.mark.slow
@pytest.mark.parametrize("topic", TOPICS)
def test_runs_with_the_stubs_and_reports_not_attempted(executed, topic):
    run = executed[(topic, "stubs")]
    assert run.returncode == 0 and not _errors(run.nb), (_errors(run.nb), run.stderr)
    verdicts = _verdicts(run.nb)
    assert verdicts and all(status == "NOT ATTEMPTED" for _, status in verdicts), verdicts
    n = len(questions_for(topic))
    summary = msg.SUMMARY.format(topic=topic, passed=0, failed=0, not_attempted=n)
    assert summary in _stdout(run.nb)
