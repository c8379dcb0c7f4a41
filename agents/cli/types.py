"""Argument types shared by every ``dsbp`` subcommand: ``int_in(lo, hi)``, ``float_in(lo, hi)``
and ``seed_arg`` are argparse ``type=`` callables that refuse a value outside its range with a
message naming the range (argparse adds the flag name)."""

from dsbp_env._util.argtypes import MAX_SEED, float_in, int_in, seed_arg

__all__ = ["MAX_SEED", "float_in", "int_in", "seed_arg"]
