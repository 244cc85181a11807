"""Prerelocation: push a box to an intermediate pose first, so that the push to its goal becomes easy (DESIGN 5.5).

Decision variables ``z = (x, y, phi)``: the box's intermediate centre and the robot heading at the end of the
first push. The box turns with the robot, so its push headings at ``z`` are ``phi + m pi/2``: the final push
starts from one of them (``m = 0`` continues the first push without letting go; otherwise the robot re-approaches
another face). The cost is ``J(z) = L(first push) + L(final push)``, both Dubins pushing lengths at ``r_push``.

Modes (DESIGN 5.5, 5.8; ``PrerelocationConfig.mode``):

* ``straight`` (ReloPush): slide the box along its side directions in fixed steps; take the cheapest step after
  which the final push is easy and everything passes the checks.
* ``optimized`` (ReloPush-BO): local optimisation of ``J`` plus smooth penalties from the uninformed start, the
  box where it is.
* ``seeded`` (ReloPush-BOSS): the goal-line seeds (the box lands on the line through the goal along a goal push
  heading, so the final push is straight) and the best points of a coarse vectorised grid over ``(x, y, phi)``
  whose two legs are both easy and collision-free, the best verified ones refined by the same local
  optimisation; plus the cheapest straight slide (``straight_candidates``).

One call of :meth:`PrerelocationPlanner.find` runs the steps in order, one module each:

1. :mod:`.options`: the mode's intermediate poses, each with its cheapest choice of sides (legs and their costs
   in :mod:`.legs`), sorted by ``J``;
2. :mod:`.verify`: the best ``n_check`` rows at a time become real pushes and pass the exact swept checks;
3. :mod:`.refinement` (``seeded``): Nelder-Mead on ``J`` with smooth penalties from the best verified rows; a
   refined point is kept if it is cheaper and verifies too;
4. :mod:`.reapproach`: a row whose final push starts on another face needs a re-approach (a library manoeuvre
   or a transit search); the first ``n_keep`` rows that have one (or need none) are the prerelocations
   (:class:`Prerelocation`, :mod:`.candidates`).

Settings: :class:`PrerelocationConfig` (:mod:`.config`).
"""

from planner.prerelocation.candidates import Prerelocation
from planner.prerelocation.config import PRERELOCATION_MODES, PrerelocationConfig, PrerelocationMode
from planner.prerelocation.planner import PrerelocationPlanner

__all__ = ["PRERELOCATION_MODES", "Prerelocation", "PrerelocationConfig", "PrerelocationMode", "PrerelocationPlanner"]
