"""``python -m reliability.cli`` runs ``frog``."""
import sys

from . import main

sys.exit(main())
