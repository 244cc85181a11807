"""Charts: training curves and benchmark bars (matplotlib), none of them a picture of the world.

Curves of training runs (:func:`save_curve_picture`, :func:`save_curves_picture`), the grouped bars of a
benchmark (:func:`save_bench_picture`), the success rates of an evaluation with their intervals
(:func:`save_success_picture`) and planners against the number of boxes (:func:`save_scaling_picture`), each
written to a file atomically. Matplotlib is imported by the functions that draw, so importing this module loads no
drawing backend.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from relopush_env.render.colours import BOX_COLOURS, box_colour
from relopush_env.render.figures import save_figure


def save_curve_picture(
    x: ArrayLike, y: ArrayLike, path: str | Path, xlabel: str, ylabel: str, title: str | None = None
) -> Path:
    """Draw one curve (e.g. a success rate over training steps) and write it to ``path``, atomically."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 3.2), dpi=110)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(np.asarray(x, dtype=float), np.asarray(y, dtype=float), "o-", color=BOX_COLOURS[0], ms=3)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title, fontsize=9)
    return save_figure(fig, path)


def save_curves_picture(
    curves: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    path: str | Path,
    xlabel: str,
    title: str | None = None,
) -> Path:
    """Draw several curves, one panel each, over a shared x axis (e.g. a training loss and a validation score)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 1.2 + 2.0 * len(curves)), dpi=110)
    axes = fig.subplots(len(curves), 1, sharex=True, squeeze=False)[:, 0]
    for i, (ax, (label, (x, y))) in enumerate(zip(axes, curves.items(), strict=True)):
        ax.plot(np.asarray(x, dtype=float), np.asarray(y, dtype=float), "o-", color=box_colour(i), ms=3)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(xlabel)
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


#: A benchmark aggregate to draw: (family, planner, success rate in [0, 1], median planning time s, mean push m).
BenchBar = tuple[str, str, float, float, float]


def save_bench_picture(bars: list[BenchBar], path: str | Path) -> Path:
    """Grouped bars per family and planner: success rate, median planning time (log scale), mean push length."""
    from matplotlib.figure import Figure

    families = list(dict.fromkeys(b[0] for b in bars))
    planners = list(dict.fromkeys(b[1] for b in bars))
    values = {(b[0], b[1]): b[2:] for b in bars}
    fig = Figure(figsize=(max(6.0, 1.3 * len(families) + 3.0), 8.0), dpi=110)
    axes = fig.subplots(3, 1, sharex=True)
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(families), dtype=float)
    titles = ("success rate", "median planning time of successes [s]", "mean pushing length of successes [m]")
    for row, (ax, title) in enumerate(zip(axes, titles, strict=True)):
        for j, planner in enumerate(planners):
            ys = [values.get((f, planner), (math.nan,) * 3)[row] for f in families]
            ax.bar(x + (j - (len(planners) - 1) / 2) * width, ys, width, label=planner, color=box_colour(j))
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylim(0.0, 1.05)
    times = [b[3] for b in bars if b[3] > 0]
    if times:
        # Bars on a log axis grow from its bottom: put it a decade below the fastest so heights compare.
        axes[1].set_yscale("log")
        axes[1].set_ylim(10.0 ** math.floor(math.log10(min(times)) - 1.0), 2.0 * max(times))
    axes[0].legend(fontsize=7, ncol=min(5, len(planners)), loc="lower left")
    axes[-1].set_xticks(x, families)
    fig.tight_layout()
    return save_figure(fig, path)


@dataclass(frozen=True)
class SuccessBar:
    """One bar of an evaluation picture: an agent (or a group of agents) and its runs.

    Attributes:
        label: The agent's name or the group's label.
        rate: The bar's length: the mean success rate over the runs, in [0, 1].
        runs: Each run's (success rate, lower end, upper end of its interval), in [0, 1].
    """

    label: str
    rate: float
    runs: tuple[tuple[float, float, float], ...]


def save_success_picture(sections: Sequence[tuple[str, Sequence[SuccessBar]]], path: str | Path,
                         interval: str = "Wilson 95 %") -> Path:  # fmt: skip
    """Horizontal success bars, one panel per section, each run's rate a dot with its interval as a whisker.

    Agents are named on the vertical axis and the legend sits under the panels, so that neither covers a bar
    however many agents there are; the mean of each bar is written at its right.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    heights = [max(1, len(bars)) for _, bars in sections]
    # An agent keeps its colour in every panel.
    colours = {label: box_colour(i) for i, label in enumerate(dict.fromkeys(b.label for _, bars in sections
                                                                           for b in bars))}  # fmt: skip
    fig = Figure(figsize=(7.0, 1.4 + 0.32 * sum(heights) + 0.6 * len(sections)), dpi=110, layout="constrained")
    axes = fig.subplots(len(sections), 1, sharex=True, squeeze=False, gridspec_kw={"height_ratios": heights})[:, 0]
    for ax, (title, bars) in zip(axes, sections, strict=True):
        y = np.arange(len(bars), dtype=float)
        ax.barh(y, [b.rate for b in bars], 0.7, color=[colours[b.label] for b in bars], alpha=0.35)
        for yi, bar in zip(y, bars, strict=True):
            # Several runs (seeds, trainings) spread over the bar's height, each with its own interval.
            offsets = np.linspace(-0.22, 0.22, len(bar.runs)) if len(bar.runs) > 1 else np.zeros(1)
            for dy, (rate, low, high) in zip(offsets, bar.runs, strict=True):
                whisker = ax.errorbar(rate, yi + dy, xerr=[[rate - low], [high - rate]], fmt="o", ms=3.5,
                                          color="black", elinewidth=1.0, capsize=2.5)  # fmt: skip
                for artist in whisker.get_children():
                    artist.set_clip_on(False)  # a rate of 0 or 1 sits on the frame, whole
            ax.text(1.03, yi, "-" if math.isnan(bar.rate) else f"{100 * bar.rate:.1f} %", va="center", fontsize=7,
                    transform=ax.get_yaxis_transform())  # fmt: skip
        ax.set_yticks(y, [b.label for b in bars], fontsize=8)
        ax.set_ylim(len(bars) - 0.5, -0.5)
        ax.set_xlim(0.0, 1.0)
        ax.set_title(title, fontsize=9, loc="left")
        ax.grid(axis="x", alpha=0.3)
    axes[-1].set_xlabel("success rate")
    handles = [
        Patch(color=box_colour(0), alpha=0.35, label="mean success over the runs"),
        Line2D([], [], color="black", marker="o", ms=3.5, lw=1.0, label=f"a run (a seed) with its {interval} interval"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=7, frameon=False)
    return save_figure(fig, path)


@dataclass(frozen=True)
class ScalingMark:
    """One point of a scaling curve: a planner at one box count.

    Attributes:
        n_boxes: Boxes of the instances.
        rate: Success rate, in [0, 1].
        low: Lower end of its interval.
        high: Upper end of its interval.
        median_time_s: Median planning time of the solved instances, seconds (NaN: none solved).
        push_ratio: Median pushing length over the witness's on the solved witnessed instances (NaN: none).
    """

    n_boxes: int
    rate: float
    low: float
    high: float
    median_time_s: float
    push_ratio: float


def save_scaling_picture(curves: Mapping[str, Sequence[ScalingMark]], path: str | Path) -> Path:
    """Planners against the number of boxes, a line each: success, planning time, pushing length.

    Panels: the success rate with its interval as whiskers, the median planning time of the solved instances
    (log scale) and, when some point has one, the pushing length over the witness plan's.
    """
    from matplotlib.figure import Figure

    with_ratio = any(not math.isnan(m.push_ratio) for marks in curves.values() for m in marks)
    panels = 3 if with_ratio else 2
    fig = Figure(figsize=(6.0, 1.0 + 2.4 * panels), dpi=110, layout="constrained")
    axes = fig.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]
    # Planners side by side at one box count: a small offset keeps their whiskers apart.
    offsets = np.linspace(-0.15, 0.15, len(curves)) if len(curves) > 1 else np.zeros(1)
    for i, (planner, marks) in enumerate(curves.items()):
        colour = box_colour(i)
        x = np.array([m.n_boxes for m in marks], dtype=float) + offsets[i]
        rate = np.array([m.rate for m in marks])
        err = np.array([[m.rate - m.low for m in marks], [m.high - m.rate for m in marks]])
        axes[0].errorbar(x, rate, yerr=err, fmt="o-", ms=3.5, capsize=2.5, color=colour, label=planner)
        axes[1].plot(x, [m.median_time_s for m in marks], "o-", ms=3.5, color=colour)
        if with_ratio:
            axes[2].plot(x, [m.push_ratio for m in marks], "o-", ms=3.5, color=colour)
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].set_ylabel("success (Wilson 95 %)", fontsize=8)
    axes[1].set_yscale("log")
    axes[1].set_ylabel("median time of the solved [s]", fontsize=8)
    if with_ratio:
        axes[2].axhline(1.0, color="grey", lw=0.8, ls="--")
        axes[2].set_ylabel("pushing length / witness's", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("boxes")
    ticks = sorted({m.n_boxes for marks in curves.values() for m in marks})
    axes[-1].set_xticks(ticks, [str(t) for t in ticks])
    fig.legend(loc="outside lower center", ncol=min(4, len(curves)), fontsize=7, frameon=False)
    return save_figure(fig, path)
