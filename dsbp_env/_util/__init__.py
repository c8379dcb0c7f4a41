"""Internal helpers shared by the packages: atomic file writes, the machine line of benchmarks,
the strict ``from_dict`` key check, the field validator of the config dataclasses, progress bars
and the array type aliases. Not a public API: import the names from their modules."""
