"""Moved to :mod:`dsbp_env.machine_info`; these names stay importable from here."""

from dsbp_env.machine_info import cpu_model, machine_summary

__all__ = ["cpu_model", "machine_summary"]
