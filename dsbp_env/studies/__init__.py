"""Reproducible studies of the paper's results (compute modules separate from figures/reports)."""
