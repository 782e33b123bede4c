"""A student's figures: what their code did beside what the reference does.

One figure per question that lost points, from the data the judge kept for its
public cases (:mod:`grader.engine.judge.figures`; the testbed's curves from its
judge), drawn with the kit's own plotting helpers (:mod:`assignments.plotting`):

* ``testbed``: every testbed case's curves over its reference band (Figure 2.2);
* ``values``: the 4x3 world's state values, yours beside the reference's;
* ``qvalues``: the 4x3 world's Q-value display (four values a cell), yours beside Q*;
* ``greedy``: CliffWalking's greedy values and actions, yours above Q*'s.

Every value is clipped before it is drawn (a curve of 1.7e308 draws at the edge of
the axes, never breaks matplotlib), and :func:`draw` never raises: a figure that
fails is left out with a note, and costs no one a point.  PNG bytes from an Agg
canvas (no display, no pyplot figure), without a timestamp, so the same grades
give the same bytes; each with its text alternative (:func:`alt_text`).
"""

from __future__ import annotations

import io
import sys
from functools import cache
from typing import Any

import numpy as np

from grader.engine import profile
from grader.engine.judge.figures import CLIFF, CLIP, WORLD_4X3
from grader.engine.report.model import FigureView, num

DPI = 72
YOURS, REFERENCE = "yours", "the reference"


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _png(fig, *, tight: bool = True) -> bytes:
    """The figure as PNG bytes; ``tight=False`` when the figure's margins are set
    (a tight bounding box draws the whole figure twice)."""
    buf = io.BytesIO()
    extra = {"bbox_inches": "tight"} if tight else {}
    fig.savefig(buf, format="png", metadata={"Software": None}, **extra)
    return buf.getvalue()


def _helpers():
    """:mod:`assignments.plotting`, on the Agg backend (it imports pyplot)."""
    if "matplotlib.pyplot" not in sys.modules:
        import matplotlib

        matplotlib.use("Agg")
    import assignments.plotting as plotting

    return plotting


def _finite(a: Any, low: float = -CLIP, high: float = CLIP) -> np.ndarray:
    x = np.asarray(a, dtype=float)
    return np.clip(np.nan_to_num(x, nan=0.0, posinf=high, neginf=low), low, high)


# ------------------------------------------------------------------------- testbed
def plot_question(plots: list[dict[str, Any]]) -> bytes | None:
    """A question's testbed figure: every testbed case's curves over its reference
    band, one colour per epsilon (the book's Figure 2.2: average reward and % optimal
    action against the step); None when no case has a testbed plot."""
    runs = [p for p in plots if p.get("kind") == "testbed"]
    if not runs:
        return None
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig = _figure(11, 3.4)
    fig.subplots_adjust(left=0.06, right=0.77, bottom=0.15, top=0.9, wspace=0.22)
    titles = ("average reward", "% optimal action")
    axes = fig.subplots(1, 2)
    for k, plot in enumerate(runs):
        colour = f"C{k}"
        for i, ax in enumerate(axes):
            scale = 100 if i else 1
            mean = scale * _finite(plot["mean"][i])
            sd = scale * _finite(plot["sd"][i], 0.0)
            lo, hi = float(np.min(mean - 2 * sd)), float(np.max(mean + 2 * sd))
            span = max(hi - lo, 1.0)  # a curve far off the band is drawn at its edge
            got = _finite(scale * _finite(plot["got"][i]), lo - span, hi + span)
            steps = np.arange(1, got.size + 1)
            band = np.arange(1, mean.size + 1)
            ax.fill_between(band, mean - 2 * sd, mean + 2 * sd, color=colour, alpha=0.18, lw=0)
            ax.plot(band, mean, color=colour, lw=0.8, ls="--")
            label = f"epsilon = {plot['epsilon']}: {plot.get('runs', '?')} runs, {got.size} steps"
            ax.plot(steps, got, color=colour, lw=1.1, label=label)
    for i, ax in enumerate(axes):
        ax.set_xlabel("step")
        ax.set_title(titles[i])
    handles, labels = axes[0].get_legend_handles_labels()
    handles += [Line2D([], [], color="0.3", lw=0.8, ls="--"), Patch(color="0.3", alpha=0.18)]
    labels += ["reference mean", "reference mean ± 2 sd"]
    fig.legend(handles, labels, loc="center right", fontsize=8, title="your run_testbed")
    return _png(fig, tight=False)


# ---------------------------------------------------------------------- the tables
@cache
def _world():
    import gymnasium as gym

    import assignments  # noqa: F401 (registers the worlds)

    return gym.make(WORLD_4X3).unwrapped


class _CliffGrid:
    """CliffWalking (4 x 12, state = row * 12 + column, row 0 on top) in the shape the
    kit's grid helpers draw: cells by ``(x, y)`` from the bottom left, no exit cells,
    a terminal state past the last cell."""

    grid_shape = (12, 4)
    exit_states: tuple[int, ...] = ()
    terminal_state = 48
    labels = [""] * 48 + ["x"]

    class layout:  # noqa: N801 (read as env.layout.name)
        name = "CliffWalking"
        exits: dict = {}

    @property
    def unwrapped(self):
        return self

    def cell_xy(self, s: int) -> tuple[int, int]:
        return s % 12, 3 - s // 12


def _as_dict(values: list) -> dict:
    env = _world()
    return {env.labels[s]: v for s, v in enumerate(values) if v is not None}


def _values(data: dict) -> bytes:
    plotting = _helpers()
    fig = _figure(10, 3.3)
    axes = fig.subplots(1, 2)
    for ax, key, title in ((axes[0], "yours", YOURS), (axes[1], "reference", REFERENCE)):
        table = _as_dict(data.get(key) or [])
        plotting.plot_grid_values(_world(), table, ax=ax, title=title)
    return _png(fig)


def _qvalues(data: dict) -> bytes:
    plotting = _helpers()
    fig = _figure(12, 3.8)
    axes = fig.subplots(1, 2)
    plotting.plot_q_values(_world(), _finite(data["yours"]), ax=axes[0], title=YOURS)
    plotting.plot_q_values(_world(), _finite(data["reference"]), ax=axes[1], title="Q*")
    return _png(fig)


def _greedy(data: dict) -> bytes:
    plotting = _helpers()
    fig = _figure(9, 6.2)
    axes = fig.subplots(2, 1)
    for ax, key, title in ((axes[0], "yours", YOURS), (axes[1], "reference", "Q*")):
        q = _finite(data[key])
        title = f"{title}: max_a Q(s, a) and the greedy action"
        plotting.plot_grid_values(_CliffGrid(), q.max(axis=1), policy=q.argmax(axis=1),
                                  ax=ax, title=title, fmt="{:.0f}")  # fmt: skip
    return _png(fig)


_TABLES = {"values": _values, "qvalues": _qvalues, "greedy": _greedy}


# ----------------------------------------------------------------- text and guard
def alt_text(qid: str, data: list[dict]) -> str:
    """What the figure shows, in words, with the largest difference where there is one."""
    first = data[0]
    kind = first.get("kind")
    if kind == "testbed":
        eps = ", ".join(str(d.get("epsilon")) for d in data)
        return (
            f"{qid}: your average reward and % optimal action per step (epsilon = {eps}), "
            "each over the reference's mean and a band of 2 standard deviations"
        )
    what = {
        "values": "the 4x3 world's state values, yours (left) and the reference's (right)",
        "qvalues": "the 4x3 world's Q-values, four per cell, yours (left) and Q* (right)",
        "greedy": "CliffWalking's greedy values and actions, yours (top) and Q*'s (bottom)",
    }[kind]
    text = f"{qid}: {what}, for the case '{first.get('case', '')}'"
    if first.get("clipped"):
        text += f"; values that are not numbers or beyond ±{CLIP:g} are drawn clipped"
    text += _largest_difference(first) + "."
    return text.replace("[", "(").replace("]", ")")  # it is a Markdown image's alt too


def _largest_difference(data: dict) -> str:
    yours, ref = data.get("yours"), data.get("reference")
    if yours is None:
        return "; your function returned no table to draw"
    if data["kind"] == "values":
        diffs = [(abs(a - b), s, a, b) for s, (a, b) in enumerate(zip(yours, ref, strict=False))
                 if a is not None and b is not None]  # fmt: skip
        missing = sum(a is None and b is not None for a, b in zip(yours, ref, strict=False))
        if not diffs:
            return ""
        d, s, a, b = max(diffs)
        label = _world().labels[s]
        text = f"; the largest difference is at {label}: yours {num(a)}, the reference {num(b)}"
        return text + (f"; {missing} states have no value of yours" if missing else "")
    a, b = _finite(yours), _finite(ref)
    if a.shape != b.shape:
        return ""
    if data["kind"] == "greedy":
        differ = int(np.sum(a.argmax(axis=1) != b.argmax(axis=1)))
        return f"; the greedy action differs in {differ} of {a.shape[0]} states"
    s, act = np.unravel_index(int(np.argmax(np.abs(a - b))), a.shape)
    return (
        f"; the largest difference is at {_world().labels[s]}, action {int(act)}: yours "
        f"{num(float(a[s, act]))}, Q* {num(float(b[s, act]))}"
    )


@profile.staged("figures")
def draw(qid: str, plots: list[dict]) -> tuple[bytes, FigureView] | None:
    """A question's figure and its text alternative, or None if it has none; raises
    only to say why it could not be drawn (the caller leaves it out with a note)."""
    if not plots:
        return None
    testbed = plot_question(plots)
    if testbed is not None:
        return testbed, FigureView(qid, alt_text(qid, [p for p in plots if p["kind"] == "testbed"]))
    drawable = [p for p in plots if p.get("kind") in _TABLES]
    if not drawable:
        return None
    # the first public case whose table came back is the one drawn
    data = next((p for p in drawable if p.get("yours") is not None), drawable[0])
    if data.get("yours") is None and data["kind"] != "values":
        return None
    return _TABLES[data["kind"]](data), FigureView(qid, alt_text(qid, [data]))


__all__ = ["CLIFF", "draw", "plot_question"]
