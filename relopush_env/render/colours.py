"""The palette of every drawing: box colours, the robot colour, and colours as RGB over white.

Pictures, frames and charts take their colours from here, so that a box has the same colour in a scenario
picture, a plan picture and an episode frame. Plain data and arithmetic: no drawing backend is imported, so that
any renderer (matplotlib, PIL, numpy) can use it.
"""

from __future__ import annotations

#: One colour per box, cycled.
BOX_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
               "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173")  # fmt: skip
ROBOT_COLOUR = "#444444"
#: The floor inside the workspace and everything beyond its boundary (the walls) in the observation images
#: (:mod:`relopush_env.render.raster`).
FLOOR_COLOUR = "#ffffff"
WALL_COLOUR = "#303030"
#: The robot's front bumper in the observation images (the frames draw it as a black line).
BUMPER_COLOUR = "#000000"


def box_colour(index: int) -> str:
    """The drawing colour of the box at that index."""
    return BOX_COLOURS[index % len(BOX_COLOURS)]


def rgb(colour: str) -> tuple[int, int, int]:
    """An RGB colour ``#rrggbb`` as 8-bit ``(r, g, b)``."""
    return int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16)


def blend(colour: str, alpha: float) -> tuple[int, int, int]:
    """An RGB colour ``#rrggbb`` blended with alpha over a white background, as 8-bit ``(r, g, b)``."""
    r, g, b = (round(alpha * c + (1.0 - alpha) * 255.0) for c in rgb(colour))
    return r, g, b


def shade(colour: str, factor: float) -> str:
    """A colour ``#rrggbb`` darkened towards black: each channel times ``factor`` (in ``[0, 1]``), rounded."""
    r, g, b = (round(factor * c) for c in rgb(colour))
    return f"#{r:02x}{g:02x}{b:02x}"
