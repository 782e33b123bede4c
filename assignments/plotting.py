"""Plotting helpers for the notebooks (matplotlib; work with any backend, including Agg).

Every function draws on the Axes it is given (``ax=None`` makes a new figure) and
returns the Axes, so plots compose::

    fig, (left, right) = plt.subplots(1, 2)
    plot_grid_values(env, V_mc, ax=left, title="Monte Carlo")
    plot_grid_values(env, V_td, ax=right, title="TD(0)")

* :func:`plot_grid_values` -- values (and a policy) on a grid world's cells.
* :func:`plot_learning_curves` -- returns per episode, smoothed, with optional bands.
* :func:`plot_bandit_curves` -- Sutton & Barto's Figure 2.2 (two panels).

The artists carry a ``gid`` (``"value"``, ``"label"``, ``"exit"``, ``"policy"``,
``"reference"``) so that they can be found again, e.g. in tests.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from assignments.envs.gridworld import ACTIONS

__all__ = ["plot_bandit_curves", "plot_grid_values", "plot_learning_curves"]

_ARROW = {0: (0.0, 1.0), 1: (1.0, 0.0), 2: (0.0, -1.0), 3: (-1.0, 0.0)}
_WALL_GREY = "0.45"


# --------------------------------------------------------------------- grid values
def _values_per_state(env: Any, V: Any) -> np.ndarray:
    n = len(env.labels)
    if isinstance(V, Mapping):
        out = np.zeros(n)
        for label, value in V.items():
            out[env.state_of(label)] = float(value)
        return out
    arr = np.asarray(V, dtype=float)
    if arr.ndim == 2:
        raise ValueError(
            f"V must be one value per state, got shape {arr.shape}; "
            "for a Q table pass Q.max(axis=1)"
        )
    if arr.shape == (n - 1,):  # the cells only, without the terminal state
        arr = np.append(arr, 0.0)
    if arr.shape != (n,):
        raise ValueError(f"V must have shape ({n},) (one value per state), got {arr.shape}")
    return arr


def _actions_per_state(env: Any, policy: Any) -> dict[int, int]:
    """State -> action index to draw (exit cells, 'exit' and the terminal get none)."""
    n = len(env.labels)
    skip = set(env.exit_states) | {env.terminal_state}
    out: dict[int, int] = {}
    if isinstance(policy, Mapping):
        for label, action in policy.items():
            s = env.state_of(label)
            if s in skip or action == "exit":
                continue
            a = ACTIONS.index(action) if isinstance(action, str) and action in ACTIONS else action
            if not isinstance(a, int | np.integer) or not 0 <= a < len(ACTIONS):
                raise ValueError(f"policy[{label!r}] must be one of {ACTIONS}, got {action!r}")
            out[s] = int(a)
        return out
    arr = np.asarray(policy)
    if arr.shape not in ((n,), (n - 1,)) or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"policy must be an int array of shape ({n},) or a dict label -> action")
    for s, a in enumerate(arr):
        if s in skip:
            continue
        if not 0 <= a < len(ACTIONS):
            raise ValueError(f"policy[{s}] must be in [0, {len(ACTIONS)}), got {a}")
        out[s] = int(a)
    return out


def _new_axes(figsize: tuple[float, float]) -> Axes:
    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def plot_grid_values(
    env: Any,
    V: Any,
    policy: Any = None,
    ax: Axes | None = None,
    title: str | None = None,
    fmt: str = "{:.2f}",
) -> Axes:
    """Heat map of state values on a grid world, with an optional policy as arrows.

    Each cell shows its label (top left), its value (centre, ``fmt``) and, for exits,
    the exit reward; walls are grey; exit cells have a thick black border.  The colour
    scale is symmetric around 0 (red negative, green positive).

    Args:
        env: A grid world (``gymnasium.make("rlcourse/GridWorld4x3-v0")``, wrapped or not).
        V: Values, an array indexed by state (the terminal ``"x"`` may be left out) or a
            dict keyed by label (a missing label means 0.0).
        policy: Optional, an int array of actions per state or a dict label -> action
            name (``"north"`` ...; ``"exit"`` is not drawn).
        ax: Axes to draw on (default: a new figure).
        title: Axes title (default: the world's name).
        fmt: Format of the values.

    Returns:
        The Axes.
    """
    env = env.unwrapped
    values = _values_per_state(env, V)
    width, height = env.grid_shape
    cells = [s for s in range(len(env.labels)) if s != env.terminal_state]
    grid = np.full((height, width), np.nan)
    for s in cells:
        x, y = env.cell_xy(s)
        grid[y, x] = values[s]
    vmax = float(np.max(np.abs(values[cells]))) or 1.0
    norm = Normalize(vmin=-vmax, vmax=vmax)
    cmap = plt.get_cmap("RdYlGn").with_extremes(bad=_WALL_GREY)

    if ax is None:
        ax = _new_axes((1.7 * width + 1.4, 1.7 * height + 0.5))
    image = ax.imshow(grid, origin="lower", cmap=cmap, norm=norm, extent=(0, width, 0, height))
    ax.get_figure().colorbar(image, ax=ax, label="V(s)", shrink=0.9)

    exits = set(env.exit_states)
    for s in cells:
        x, y = env.cell_xy(s)
        rgba = cmap(norm(values[s]))
        dark = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2] < 0.45
        colour = "white" if dark else "black"
        label = env.labels[s]
        label_text = label if isinstance(label, str) else "(" + ",".join(map(str, label)) + ")"
        ax.text(
            x + 0.06,
            y + 0.94,
            label_text,
            ha="left",
            va="top",
            fontsize=8,
            color=colour,
            alpha=0.8,
            gid="label",
        )
        ax.text(
            x + 0.5,
            y + 0.5,
            fmt.format(values[s]),
            ha="center",
            va="center",
            fontsize=13,
            fontweight="bold",
            color=colour,
            gid="value",
        )
        if s in exits:
            reward = env.layout.exits[label]
            ax.add_patch(
                Rectangle(
                    (x + 0.04, y + 0.04),
                    0.92,
                    0.92,
                    fill=False,
                    lw=3,
                    edgecolor="black",
                    gid="exit",
                )
            )
            ax.text(
                x + 0.5,
                y + 0.12,
                f"exit {reward:+g}",
                ha="center",
                va="bottom",
                fontsize=9,
                color=colour,
                gid="exit",
            )

    if policy is not None:
        for s, a in _actions_per_state(env, policy).items():
            x, y = env.cell_xy(s)
            dx, dy = _ARROW[a]
            ax.arrow(
                x + 0.5 + 0.2 * dx,
                y + 0.5 + 0.2 * dy,
                0.22 * dx,
                0.22 * dy,
                width=0.025,
                head_width=0.11,
                head_length=0.08,
                length_includes_head=True,
                color="black",
                gid="policy",
            )

    for x in range(width + 1):
        ax.axvline(x, color="white", lw=1.5)
    for y in range(height + 1):
        ax.axhline(y, color="white", lw=1.5)
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_aspect("equal")
    ax.set_title(title if title is not None else env.layout.name)
    return ax


# ------------------------------------------------------------------ learning curves
def _moving_average(y: np.ndarray, window: int) -> np.ndarray:
    return np.convolve(y, np.ones(window) / window, mode="valid")


def plot_learning_curves(
    curves: Mapping[str, Any],
    ax: Axes | None = None,
    xlabel: str = "episode",
    ylabel: str = "return",
    smooth: int = 1,
    band: Mapping[str, tuple[Any, Any]] | None = None,
) -> Axes:
    """One line per curve, optionally smoothed, with optional shaded bands.

    With ``smooth = w > 1`` each point is the mean of the last ``w`` values (a trailing
    moving average), plotted at the episode that ends the window, so the line starts at
    episode ``w``.  Bands are smoothed the same way.

    Args:
        curves: Label -> values per episode (1-D), e.g. ``{"Q-learning": returns}``.
        ax: Axes to draw on (default: a new figure).
        xlabel: x-axis label.
        ylabel: y-axis label.
        smooth: Moving-average window, a positive int (1 = no smoothing).
        band: Optional label -> ``(lo, hi)`` arrays as long as the curve, e.g. the mean
            plus and minus one standard error; drawn shaded in the line's colour.

    Returns:
        The Axes.
    """
    if not isinstance(smooth, int | np.integer) or isinstance(smooth, bool) or smooth < 1:
        raise ValueError(f"smooth must be a positive int, got {smooth!r}")
    band = dict(band or {})
    unknown = set(band) - set(curves)
    if unknown:
        raise ValueError(f"band has labels {sorted(unknown)} that are not in curves")
    if ax is None:
        ax = _new_axes((7.0, 4.0))
    for label, values in curves.items():
        y = np.asarray(values, dtype=float)
        if y.ndim != 1:
            raise ValueError(f"curve {label!r} must be 1-D, got shape {y.shape}")
        if smooth > len(y):
            raise ValueError(f"smooth={smooth} is longer than curve {label!r} ({len(y)} points)")
        x = np.arange(smooth, len(y) + 1)
        (line,) = ax.plot(x, _moving_average(y, smooth), label=label, lw=1.8)
        if label in band:
            lo, hi = (np.asarray(b, dtype=float) for b in band[label])
            if lo.shape != y.shape or hi.shape != y.shape:
                raise ValueError(f"band[{label!r}] must be two arrays of shape {y.shape}")
            ax.fill_between(
                x,
                _moving_average(lo, smooth),
                _moving_average(hi, smooth),
                color=line.get_color(),
                alpha=0.2,
                lw=0,
            )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel if smooth == 1 else f"{ylabel} (moving average of {smooth})")
    ax.grid(alpha=0.3)
    if curves:
        ax.legend()
    return ax


# -------------------------------------------------------------------- bandit curves
def plot_bandit_curves(
    results: Mapping[str, tuple[Any, Any]],
    axes: Sequence[Axes] | None = None,
    reference: Mapping[str, tuple[float, float]] | None = None,
) -> tuple[Axes, Axes]:
    """Sutton & Barto's Figure 2.2: average reward and % optimal action per step.

    Args:
        results: Label -> ``(mean_reward, optimal_fraction)``, two arrays of shape
            ``(steps,)`` as returned by ``run_testbed``; ``optimal_fraction`` in [0, 1]
            (plotted as a percentage).
        axes: Two Axes (reward, optimal) to draw on (default: a new 1x2 figure).
        reference: Optional label -> ``(reward_at_1000, optimal_at_1000)``, the values
            to compare with at step 1000 (``optimal`` again a fraction), drawn as a
            dashed line and a marker in the colour of the matching result.

    Returns:
        The two Axes ``(reward_ax, optimal_ax)``.
    """
    reference = dict(reference or {})
    for label, (_, optimal) in reference.items():
        if not 0.0 <= optimal <= 1.0:
            raise ValueError(
                f"reference[{label!r}]: the optimal-action value must be a fraction in [0, 1], "
                f"got {optimal!r} (did you mean {optimal / 100:g}?)"
            )
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(12.0, 4.2), layout="constrained")
    if len(axes) != 2:
        raise ValueError(f"axes must be two Axes (reward, optimal), got {len(axes)}")
    reward_ax, optimal_ax = axes[0], axes[1]

    colours: dict[str, str] = {}
    for label, (mean_reward, optimal_fraction) in results.items():
        reward = np.asarray(mean_reward, dtype=float)
        optimal = np.asarray(optimal_fraction, dtype=float)
        if reward.ndim != 1 or reward.shape != optimal.shape:
            raise ValueError(
                f"results[{label!r}] must be two 1-D arrays of one shape, "
                f"got {reward.shape} and {optimal.shape}"
            )
        steps = np.arange(1, len(reward) + 1)
        (line,) = reward_ax.plot(steps, reward, label=label, lw=1.2)
        colours[label] = line.get_color()
        optimal_ax.plot(steps, 100.0 * optimal, label=label, lw=1.2, color=colours[label])

    for label, (reward_ref, optimal_ref) in reference.items():
        colour = colours.get(label, "0.3")
        for ax, value in ((reward_ax, reward_ref), (optimal_ax, 100.0 * optimal_ref)):
            ax.axhline(value, color=colour, ls="--", lw=1, alpha=0.8, gid="reference")
            ax.scatter(
                [1000],
                [value],
                color=colour,
                marker="o",
                s=36,
                zorder=3,
                edgecolor="black",
                gid="reference",
            )

    for ax, ylabel, title in (
        (reward_ax, "average reward", "Average reward"),
        (optimal_ax, "% optimal action", "% Optimal action"),
    ):
        ax.set_xlabel("steps")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        handles, _ = ax.get_legend_handles_labels()
        if reference:
            handles.append(
                Line2D(
                    [],
                    [],
                    color="0.3",
                    ls="--",
                    marker="o",
                    markeredgecolor="black",
                    label="reference at step 1000",
                )
            )
        if handles:
            ax.legend(handles=handles, loc="lower right")
    optimal_ax.set_ylim(0, 100)
    return reward_ax, optimal_ax
