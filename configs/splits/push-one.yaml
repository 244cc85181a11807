# Low-level split (docs/design.md 6d): the held-out relopush/PushOne-v0 episodes of BENCHMARKS.md, seeds 2,000,000
# to 2,000,499 (no demonstration, training or training-curve episode uses them).
name: push-one
level: low
description: "one box to its goal, placed by the environment from each seed (2000000 to 2000499)."
seeds: {first: 2000000, count: 500}
