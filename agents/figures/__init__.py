"""Figures of the agents package (each module writes PNGs; no plotting inside algorithms)."""
