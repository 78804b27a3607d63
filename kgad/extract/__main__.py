import sys

from kgad.extract.cli import main

sys.exit(main())
