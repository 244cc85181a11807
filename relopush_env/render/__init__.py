"""All drawing of the project: pictures of the world, episode frames, and charts (docs/design.md section 4).

Other modules hand this package data and get pictures, frames or windows back; no module outside it imports a
drawing backend (``tests/test_layers.py``). One module per kind of drawing, sharing one palette:

* :mod:`~relopush_env.render.world`: the world drawn: scenario and plan pictures (matplotlib), RGB episode frames
  (PIL), the window of ``render_mode="human"``;
* :mod:`~relopush_env.render.raster`: the top-down images of pixel observations, numpy only, drawn at every step;
* :mod:`~relopush_env.render.charts`: drawings that are not of the world: training curves, benchmark bars, success
  rates with their intervals;
* :mod:`~relopush_env.render.colours`: the palette (box and robot colours, RGB over white), backend-free;
* :mod:`~relopush_env.render.figures`: matplotlib figures written to files, atomically.

A renderer of another backend is one more module beside these, drawing with the same palette. Backends are
imported inside the functions that draw, so ``import relopush_env.render`` loads neither matplotlib nor PIL. The
package re-exports the public names of its modules.
"""

from relopush_env.render.charts import (
    BenchBar,
    ScalingMark,
    SuccessBar,
    save_bench_picture,
    save_curve_picture,
    save_curves_picture,
    save_scaling_picture,
    save_success_picture,
)
from relopush_env.render.colours import BOX_COLOURS, ROBOT_COLOUR, blend, box_colour, rgb, shade
from relopush_env.render.figures import save_figure
from relopush_env.render.raster import PixelView, TopDownRaster, fill_convex, fill_disc, fit_view
from relopush_env.render.world import (
    ROLE_COLOURS,
    TRANSIT_FORWARD_COLOUR,
    TRANSIT_REVERSE_COLOUR,
    FrameWindow,
    PlanLike,
    PushLike,
    TransitLike,
    draw_box,
    draw_goal,
    draw_plan,
    draw_robot,
    draw_scenario,
    draw_workspace,
    new_figure,
    plan_end_poses,
    render_frame,
    save_plan_picture,
    save_scenario_picture,
)

__all__ = [
    "BOX_COLOURS",
    "ROBOT_COLOUR",
    "ROLE_COLOURS",
    "TRANSIT_FORWARD_COLOUR",
    "TRANSIT_REVERSE_COLOUR",
    "BenchBar",
    "FrameWindow",
    "PixelView",
    "PlanLike",
    "PushLike",
    "ScalingMark",
    "SuccessBar",
    "TopDownRaster",
    "TransitLike",
    "blend",
    "box_colour",
    "draw_box",
    "draw_goal",
    "draw_plan",
    "draw_robot",
    "draw_scenario",
    "draw_workspace",
    "fill_convex",
    "fill_disc",
    "fit_view",
    "new_figure",
    "plan_end_poses",
    "render_frame",
    "rgb",
    "save_bench_picture",
    "save_curve_picture",
    "save_curves_picture",
    "save_figure",
    "save_plan_picture",
    "save_scaling_picture",
    "save_scenario_picture",
    "save_success_picture",
    "shade",
]
