"""``python -m agents.cli``: the ``dsbp`` command."""

from agents.cli import console_main

console_main()
