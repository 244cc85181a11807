# ReloPush-BOSS with learned candidate scoring (DESIGN 6b): a scorer ranks the boxes of each node before their
# candidates are built; the best learned_top_k are built first, further waves double them (complete as boss).
# Needs a scorer: the command line loads the shipped model (agents/data/scorer) unless --scorer names another.
name: boss-learned
algorithm: pt-graph
search: dfs
prerelocation: {mode: seeded}
time_limit_s: 120.0
lazy: learned
learned_top_k: 1
# Chains of two blockers, as boss (DESIGN 5.6): the scorer stays the only difference from boss's search.
blockers: {chain: 3}
