"""Shared test helpers (scenarios, policies, planning worlds), imported as ``helpers.NAME``:
``tests/`` is on ``sys.path`` through the root ``conftest.py``."""
