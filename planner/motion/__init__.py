"""The motion layer: the robot alone or with one box attached, and nothing of rearrangement.

Dubins (:mod:`~planner.motion.dubins`) and Reeds-Shepp (:mod:`~planner.motion.reeds_shepp`) cores, push poses
(:mod:`~planner.motion.push_pose`), swept collision checks (:mod:`~planner.motion.collision`), the configuration-space
lookup (:mod:`~planner.motion.cspace`), transit planning (:mod:`~planner.motion.transit`) and the regrasp manoeuvre
library (:mod:`~planner.motion.regrasp`). Nothing here imports the rearrangement layer above it.
"""
