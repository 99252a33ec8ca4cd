"""``python -m beexp.cli``: the ``beexp`` command."""

import sys

from beexp.cli import main

sys.exit(main())
