"""Figures of the planner experiments (matplotlib, Agg); algorithms never plot."""
