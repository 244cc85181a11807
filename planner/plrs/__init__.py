"""plRS-Push, the literature baseline of the ReloPush-BOSS paper (DESIGN 5.8).

Krontiris and Bekris' non-monotone rearrangement search plRS (RSS 2015) adapted to a pushing car: a depth-first
search over box orders in which each box is pushed directly to its goal (a Dubins push at ``r_push``, with the
transit to it); a box in the way of a push is first pushed to a buffer pose off the blocked path (recursively
clearing that box's own blockers), and delivered boxes never move again.

* :mod:`.config`: :class:`PlrsPushConfig`, its configuration (``algorithm: plrs``);
* :mod:`.buffers`: buffer poses (seeded samples and straight slides) and the swept footprints they keep clear of;
* :mod:`.search`: the search (:class:`~planner.plrs.search.PlrsSearch`) and its ``ALGORITHM``.
"""

from planner.plrs.config import PlrsPushConfig

__all__ = ["PlrsPushConfig"]
