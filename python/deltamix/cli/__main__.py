"""``python -m deltamix.cli`` is the ``deltamix`` command."""

import sys

from . import main

sys.exit(main())
