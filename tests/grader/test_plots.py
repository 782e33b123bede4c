"""The report's figures: one per question, every testbed case drawn on it."""

from __future__ import annotations

import numpy as np

from grader.engine.report.plots import plot_question


def _case(epsilon: float, steps: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    curve = rng.random(steps)
    return {
        "kind": "testbed",
        "epsilon": epsilon,
        "runs": 50,
        "got": [curve.tolist(), (curve / 2).tolist()],
        "mean": [curve.tolist(), (curve / 2).tolist()],
        "sd": [np.full(steps, 0.05).tolist()] * 2,
    }


def test_every_testbed_case_is_drawn_on_one_figure(monkeypatch):
    from matplotlib.axes import Axes

    drawn = []
    real = Axes.plot
    monkeypatch.setattr(
        Axes, "plot", lambda ax, *a, **k: drawn.append(k.get("label")) or real(ax, *a, **k)
    )
    png = plot_question([_case(0.1, 100, 0), {"kind": "other"}, _case(1.0, 40, 1)])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    labels = [x for x in drawn if x]
    # two panels (reward, % optimal) per case, the student's curve labelled by its case
    assert labels == [
        "epsilon = 0.1: 50 runs, 100 steps",
        "epsilon = 0.1: 50 runs, 100 steps",
        "epsilon = 1.0: 50 runs, 40 steps",
        "epsilon = 1.0: 50 runs, 40 steps",
    ]


def test_no_testbed_case_no_figure():
    assert plot_question([]) is None
    assert plot_question([{"kind": "other"}]) is None


def test_same_cases_same_bytes():
    cases = [_case(0.1, 60, 2)]
    assert plot_question(cases) == plot_question(cases)
