"""The report's figures: a student's testbed curves against the reference bands, and
the class's score distribution with the full-marks rate per question.

PNG bytes from matplotlib's Agg canvas (no display, no global pyplot state), with
no timestamp in the metadata, so the same grades give the same bytes.
"""

from __future__ import annotations

import io
from typing import Any

from grader.engine import profile
from grader.engine.report.model import num, pass_rate
from grader.engine.results import Gradebook


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _png(fig, *, tight: bool = True) -> bytes:
    """The figure as PNG bytes; ``tight=False`` when the figure's margins are set
    (a tight bounding box draws the whole figure twice)."""
    buf = io.BytesIO()
    extra = {"bbox_inches": "tight"} if tight else {}
    fig.savefig(buf, format="png", metadata={"Software": None}, **extra)
    return buf.getvalue()


@profile.staged("figures")
def plot_question(plots: list[dict[str, Any]]) -> bytes | None:
    """A question's figure: every testbed case's curves over its reference band,
    one colour per epsilon (the book's Figure 2.2: average reward and % optimal
    action against the step); None when no case has a testbed plot."""
    runs = [p for p in plots if p.get("kind") == "testbed"]
    if not runs:
        return None
    import numpy as np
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
            got = scale * np.asarray(plot["got"][i], dtype=float)
            mean = scale * np.asarray(plot["mean"][i], dtype=float)
            sd = scale * np.asarray(plot["sd"][i], dtype=float)
            steps = np.arange(1, got.size + 1)
            ax.fill_between(steps, mean - 2 * sd, mean + 2 * sd, color=colour, alpha=0.18, lw=0)
            ax.plot(steps, mean, color=colour, lw=0.8, ls="--")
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


@profile.staged("figures")
def summary_png(book: Gradebook) -> bytes:
    import numpy as np

    qids = book.qids
    fig = _figure(10, 3 + 0.22 * len(qids))
    grid = fig.add_gridspec(2, 1, height_ratios=[1, max(1.5, 0.12 * len(qids))])
    ax = fig.add_subplot(grid[0])
    totals = [s.total for s in book.students]
    top = max((s.max_total for s in book.students), default=1) or 1
    ax.hist(totals, bins=np.linspace(0, top, 21), color="C0", edgecolor="white")
    ax.set_title(f"total points ({len(totals)} students, max {num(top)})")
    ax.set_xlabel("points")
    ax = fig.add_subplot(grid[1])
    rates = [pass_rate(book, q) for q in qids]
    y = np.arange(len(qids))[::-1]
    ax.barh(y, [100 * r for r in rates], color="C2")
    ax.set_yticks(y, qids, fontsize=7)
    ax.set_xlim(0, 100)
    ax.set_xlabel("% of students with full marks")
    fig.tight_layout()
    return _png(fig)
