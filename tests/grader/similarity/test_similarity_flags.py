"""The similarity report on a class built as code: copies flagged, independent work not.

The class is :mod:`fixtures.copies` written into real notebooks and put through the
grader's own extraction (:func:`grader.engine.kept.kept_code`), as grading does,
without running anything: one original, six disguised copies of it, four correct
solutions written independently, a renamed copy of the hidden reference, and the
notebook as handed out.
"""

from __future__ import annotations

import numpy as np
import pytest
from fixtures.classes import notebook
from fixtures.copies import COPIES, FUNCTIONS, INDEPENDENT, ORIGINAL, REFERENCE_COPY

from grader.authoring import samples
from grader.engine.kept import kept_code
from grader.similarity import flag
from grader.similarity.compare import compare_codes
from grader.similarity.corpus import Code, template_hashes
from grader.similarity.score import MIN_FINGERPRINTS, fingerprints_of

QIDS = [f"bandits.{name}" for name in FUNCTIONS]


def _codes(owner: str, nb, cohort: str = "") -> list[Code]:
    return [
        Code(f"{cohort}/{owner}" if cohort else owner, cohort, q, e["name"], e["source"], e["stub"])
        for q, e in kept_code(nb, "bandits").items()
        if q in QIDS
    ]


def _class(cohort_of_original: str = "") -> list[Code]:
    codes = _codes("original", notebook("bandits", ORIGINAL), cohort_of_original)
    for who, sources in {**COPIES, **INDEPENDENT}.items():
        codes += _codes(who, notebook("bandits", sources))
    codes += _codes("leak", notebook("bandits", REFERENCE_COPY))
    codes += _codes("stubs", samples.stub_notebook("bandits"))
    return codes


@pytest.fixture(scope="module")
def compared():
    return {ff.qid: ff for ff in compare_codes(_class()).functions}


def _flagged(ff) -> set[frozenset[str]]:
    return {frozenset({ff.scores.codes[i].owner, ff.scores.codes[j].owner}) for i, j, _ in ff.pairs}


def _owners(ff) -> list[str]:
    return [c.owner for c in ff.scores.codes]


@pytest.mark.parametrize("qid", QIDS)
@pytest.mark.parametrize("copy", sorted(COPIES))
def test_each_disguise_is_flagged_against_its_original(compared, qid, copy):
    assert frozenset({"original", copy}) in _flagged(compared[qid])


@pytest.mark.parametrize("qid", QIDS)
@pytest.mark.parametrize("author", sorted(INDEPENDENT))
def test_independent_solutions_are_not_flagged(compared, qid, author):
    ff = compared[qid]
    assert author in _owners(ff)  # compared, not left out
    assert not [p for p in _flagged(ff) if author in p]
    assert author not in [ff.scores.codes[i].owner for i, _ in ff.reference]
    assert not any(author in [ff.scores.codes[i].owner for i in c] for c in ff.clusters)


@pytest.mark.parametrize("qid", QIDS)
def test_the_copies_form_one_cluster_and_nothing_else_does(compared, qid):
    ff = compared[qid]
    clusters = [{ff.scores.codes[i].owner for i in c} for c in ff.clusters]
    assert clusters == [{"original", *COPIES}]


@pytest.mark.parametrize("qid", QIDS)
def test_a_copy_of_the_reference_is_listed_as_such(compared, qid):
    ff = compared[qid]
    matches = [ff.scores.codes[i].owner for i, _ in ff.reference]
    assert matches == ["leak"]
    assert not [p for p in _flagged(ff) if "leak" in p]  # a leak, not a pair


@pytest.mark.parametrize("qid", QIDS)
def test_the_stub_is_never_a_match(compared, qid):
    ff = compared[qid]
    assert "stubs" not in _owners(ff) and ff.scores.stubs == 1
    # and were it not recognised as one: the released notebook's k-grams count for nobody
    stub = next(c for c in _codes("stubs", samples.stub_notebook("bandits")) if c.qid == qid)
    assert stub.stub
    as_attempt = Code("stubs", "", qid, stub.name, stub.source, stub=False)
    assert len(fingerprints_of(as_attempt, template_hashes("bandits")).where) < MIN_FINGERPRINTS
    assert len(fingerprints_of(as_attempt, frozenset()).where) > 0  # the control


def test_an_earlier_class_is_compared_with_this_one_only():
    codes = _class(cohort_of_original="2025")
    ff = {f.qid: f for f in compare_codes(codes).functions}["bandits.run_testbed"]
    assert frozenset({"2025/original", "renamed"}) in _flagged(ff)
    earlier = [i for i, c in enumerate(ff.scores.codes) if c.cohort]
    assert earlier and all(np.isnan(ff.scores.scores[i, i]) for i in earlier)


def test_the_threshold_follows_each_function_s_own_spread():
    rng = np.random.default_rng(0)
    alike = np.clip(0.9 + 0.02 * rng.standard_normal(190), 0, 1)  # everyone writes it alike
    apart = np.clip(0.05 + 0.03 * rng.standard_normal(190), 0, 1)  # everyone differently
    t_alike = flag.threshold(alike, flag.PAIR_FLOOR, people=20)
    t_apart = flag.threshold(apart, flag.PAIR_FLOOR, people=20)
    assert t_alike.value > 0.95  # 0.95 is ordinary here ...
    assert t_apart.value <= 0.7  # ... and 0.7 stands out here
    assert t_apart.value == flag.PAIR_FLOOR  # never below the floor
    small = flag.threshold(apart, flag.PAIR_FLOOR, people=flag.MIN_CLASS - 1)
    assert small.value == flag.PAIR_FLOOR and small.note


def _usual_and_copies(usual: int) -> list[Code]:
    """``usual`` students writing epsilon_greedy as the reference does (each renamed its
    own way: the normalised code is the same), beside the originals, copies, independents."""
    codes = [c for c in _class() if c.qid == "bandits.epsilon_greedy" and c.owner != "leak"]
    leak = next(
        c for c in _codes("leak", notebook("bandits", REFERENCE_COPY)) if c.qid == codes[0].qid
    )
    for n in range(usual):
        source = leak.source.replace("values", f"v{n}").replace("top", f"t{n}")
        codes.append(Code(f"usual{n:02d}", "", leak.qid, leak.name, source))
    return codes


def test_the_way_most_of_the_class_writes_a_function_is_evidence_against_nobody():
    ff = compare_codes(_usual_and_copies(30)).functions[0]
    assert not ff.reference  # 30 of 41 write it as the reference does: nobody's leak
    assert ff.scores.common
    assert frozenset({"original", "renamed"}) in _flagged(ff)  # a copy is still one
    assert not [p for p in _flagged(ff) if any(o.startswith("usual") for o in p)]
    # the control: when only a few write it that way, they are listed
    few = compare_codes(_usual_and_copies(4)).functions[0]
    assert not few.scores.common
    assert sorted(few.scores.codes[i].owner for i, _ in few.reference) == [
        f"usual{n:02d}" for n in range(4)
    ]


def test_hostile_code_costs_at_most_its_own_comparison(monkeypatch):
    from grader.similarity import score

    qid, name = "bandits.run_testbed", "run_testbed"
    good = [c for c in _class() if c.qid == qid and c.owner in ("original", "renamed")]
    deep = "def run_testbed(e):\n    return " + "-" * 100_000 + "e\n"
    long = "def run_testbed(e):\n" + "".join(f"    a{i} = e + {i}\n" for i in range(3000))
    long += "    return " + " + ".join(f"a{i}" for i in range(3000)) + "\n"
    broken = "def run_testbed(e:\n"
    codes = good + [
        Code(who, "", qid, name, src)
        for who, src in (("deep", deep), ("long", long), ("broken", broken), ("ours", "# x\n"))
    ]
    real = score.fingerprints_of

    def failing(code, template):
        if code.owner == "ours":
            raise KeyError("a bug of ours")
        return real(code, template)

    monkeypatch.setattr(score, "fingerprints_of", failing)
    ff = compare_codes(codes).functions[0]  # 3000 statements in one block: not reordered
    assert frozenset({"original", "renamed"}) in _flagged(ff)  # the others are compared
    assert [c.owner for c, _ in ff.scores.failed] == ["ours"]
    assert {"deep", "broken"} <= {c.owner for c in ff.scores.short}
