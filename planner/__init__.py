"""ReloPush-BOSS planner: Dubins and Reeds-Shepp cores, collision, transit, PT-graph, search."""
