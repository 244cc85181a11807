# Witnessed training family (traces, demonstrations): 12 to 24 boxes, square and rectangular, in rooms of 4 x 5.2 m
# to 6 x 6 m, goals made by valid pushes like the dense-* evaluation families (docs/design.md 3.7). Never used for
# evaluation: its seed differs from every evaluation family's (tests/relopush_env/test_families.py checks it).
# 100 rooms, not the 1000 first planned: a room costs a few CPU-seconds to generate and much more wall time on the
# shared machine (BENCHMARKS.md, "Witnessed families"). A room is fixed by the seed and its index alone, so a larger
# family (size: N, then relopush families generate dense-train) keeps these 100 as its first ones.
# Shipped in relopush_env/data/families/dense-train.json.gz: relopush families generate dense-train.
name: dense-train
purpose: training
seed: 745213
size: 100
n_boxes: [12, 24]
rooms: [[4.0, 5.2], [4.4, 5.0], [5.2, 4.0], [5.0, 5.4], [5.6, 5.6], [6.0, 6.0]]
box_sizes: [[0.15, 0.15], [0.18, 0.18], [0.2, 0.2], [0.28, 0.14], [0.25, 0.12]]
witness:
  twice: 0.3
  straight: 0.4
  vacated: 0.5
  push_length: [0.3, 2.0]
  min_displacement: 0.4
  goal_gap: 0.2
  min_enabled: 1
