"""``python -m agents.cli``: the ``dsbp`` command."""

import sys

from agents.cli import main

sys.exit(main())
