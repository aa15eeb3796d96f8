"""``python -m deltamix`` is the ``deltamix`` command."""

import sys

from .cli import main

sys.exit(main())
