"""``python -m rl_actor``: see :mod:`rl_actor.cli`."""

import sys

from .cli import main

sys.exit(main())
