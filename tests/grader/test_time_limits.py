"""RLGRADER_TIME_SCALE multiplies every question's time limit; a value that is not a
sensible scale is refused with a message saying what it must be."""

from __future__ import annotations

import pytest

from assignments.questions import get_question
from grader.commands import main as cli_main
from grader.engine import selection
from grader.engine.time_limits import (
    MSG_BAD_SCALE,
    TIME_SCALE_ENV,
    TimeScaleError,
    time_limit,
    time_scale,
)

Q = get_question("q_learning.q_learning")


def test_unset_is_the_stated_limit_and_a_scale_multiplies_it(monkeypatch):
    monkeypatch.delenv(TIME_SCALE_ENV, raising=False)
    assert time_scale() == 1.0 and time_limit(Q) == Q.time_limit
    monkeypatch.setenv(TIME_SCALE_ENV, "2.5")
    assert time_limit(Q) == Q.time_limit * 2.5
    monkeypatch.setenv(TIME_SCALE_ENV, " ")
    assert time_limit(Q) == Q.time_limit


@pytest.mark.parametrize("raw", ["fast", "0", "-1", "nan", "inf", "100", "1e-9"])
def test_a_scale_that_is_no_sensible_number_is_refused(monkeypatch, raw):
    monkeypatch.setenv(TIME_SCALE_ENV, raw)
    with pytest.raises(TimeScaleError) as err:
        time_scale()
    assert str(err.value) == MSG_BAD_SCALE.format(value=raw, low=0.05, high=20.0)


def test_grades_made_under_another_scale_are_not_resumed(monkeypatch):
    monkeypatch.delenv(TIME_SCALE_ENV, raising=False)
    stated = selection.fingerprint(["bandits.epsilon_greedy"])
    assert selection.fingerprint(["bandits.epsilon_greedy"]) == stated
    monkeypatch.setenv(TIME_SCALE_ENV, "0.5")
    assert selection.fingerprint(["bandits.epsilon_greedy"]) != stated


def test_the_command_line_names_a_bad_scale_and_grades_nothing(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv(TIME_SCALE_ENV, "fast")
    (tmp_path / "subs" / "ann").mkdir(parents=True)
    status = cli_main(["grade", str(tmp_path / "subs"), "--out", str(tmp_path / "out"), "--quiet"])
    assert status == 2
    assert "RLGRADER_TIME_SCALE is 'fast'" in capsys.readouterr().err
    assert not (tmp_path / "out" / "gradebook.json").exists()
