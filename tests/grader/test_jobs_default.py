"""``--jobs`` left out: one student per core the grader may use (its CPU affinity)."""

from __future__ import annotations

import argparse

import pytest

from grader.commands import grade


@pytest.mark.parametrize(("cores", "want"), [({0}, 1), ({0, 1, 5}, 3), (set(range(200)), 64)])
def test_default_jobs_is_the_cores_this_process_may_use(monkeypatch, cores, want):
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: cores)
    assert grade.default_jobs() == want


def test_the_grade_command_takes_the_default_only_when_jobs_is_left_out(monkeypatch, tmp_path):
    seen = {}
    subs, out = str(tmp_path / "subs"), str(tmp_path / "out")
    (tmp_path / "subs").mkdir()

    def fake_grade_class(subs, out, **kwargs):
        seen.update(kwargs)
        raise SystemExit(0)

    monkeypatch.setattr(grade, "default_jobs", lambda: 7)
    monkeypatch.setattr("grader.engine.pipeline.grade_class", fake_grade_class)
    parser = argparse.ArgumentParser()
    grade.add_parser(parser.add_subparsers())
    for argv, want in (([subs, "--out", out], 7), ([subs, "--out", out, "--jobs", "1"], 1)):
        seen.clear()
        args = parser.parse_args(["grade", *argv])
        with pytest.raises(SystemExit):
            grade.main(args, parser)
        assert seen["jobs"] == want
