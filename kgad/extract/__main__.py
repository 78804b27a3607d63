"""``python -m kgad.extract``: see :mod:`kgad.extract.cli`."""

import sys

from kgad.extract.cli import main

sys.exit(main())
