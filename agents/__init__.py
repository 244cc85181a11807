"""Agents of relopush: the planner as an expert, learned models and reinforcement learning helpers."""
