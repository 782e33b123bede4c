"""``summary.png``: the class picture a teacher looks at first.

Left, the students x questions heatmap coloured by status (each cell also carries
the status's letter, so the picture reads without colour and in grey print);
right, the distribution of the final totals.  Drawn from :class:`.classview.ClassPicture`,
the same data as ``summary.html`` and ``summary.txt``.
"""

from __future__ import annotations

from grader.engine.report.classview import STATUS_STYLE, ClassPicture
from grader.engine.report.plots import _figure, _png


def summary_png(picture: ClassPicture) -> bytes:
    import numpy as np
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    statuses = list(STATUS_STYLE)
    n_s, n_q = len(picture.rows), len(picture.qids)
    fig = _figure(4 + 0.24 * n_q, 3.6 + 0.3 * max(n_s, 4))
    grid = fig.add_gridspec(1, 2, width_ratios=[max(n_q, 1) * 0.24, 3.2])
    ax = fig.add_subplot(grid[0])
    codes = np.array(
        [
            [statuses.index(c.status) if c.status in statuses else 0 for c in r.cells]
            for r in picture.rows
        ]
        or [[0] * n_q],  # fmt: skip
        dtype=float,
    )
    cmap = ListedColormap([STATUS_STYLE[s][0] for s in statuses])
    ax.imshow(codes, cmap=cmap, vmin=-0.5, vmax=len(statuses) - 0.5, aspect="auto")
    for i, r in enumerate(picture.rows):
        for j, c in enumerate(r.cells):
            dark = c.status in ("failed", "timeout", "error", "not_gradable", "grader_error")
            ax.text(j, i, c.letter, ha="center", va="center", fontsize=6,
                    color="white" if dark else "black")  # fmt: skip
    ax.set_xticks(range(n_q), picture.qids, rotation=90, fontsize=6)
    ax.set_yticks(range(n_s), [f"{r.student} ({r.total})" for r in picture.rows], fontsize=7)
    ax.set_title("status per student and question")
    handles = [Patch(color=STATUS_STYLE[s][0], label=f"{STATUS_STYLE[s][1]} {c.text}")
               for s, c in zip(statuses, picture.legend, strict=True)]  # fmt: skip
    fig.legend(handles=handles, loc="lower right", fontsize=7, ncol=2, frameon=False)
    ax = fig.add_subplot(grid[1])
    counts = [b.count for b in picture.bins]
    ax.bar(range(len(counts)), counts, color="C0", edgecolor="white")
    ax.set_xticks(range(len(counts)), [f"{b.low}-{b.high}" for b in picture.bins],
                  rotation=60, fontsize=7)  # fmt: skip
    ax.set_ylabel("students")
    ax.set_title(f"final totals (max {picture.max_total})")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return _png(fig, tight=False)  # the layout has set the margins: one drawing, not two
