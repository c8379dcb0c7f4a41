"""tests/clients needs the client libraries' own virtual environments (``make test-clients``).

The main test run (``make test``) skips that folder; ``DSBP_CLIENT_TESTS=1`` collects it.
"""

import os

collect_ignore = [] if os.environ.get("DSBP_CLIENT_TESTS") == "1" else ["clients"]
