"""``python -m isval_sym`` is the ``isval`` command."""
import sys

from .cli import main

sys.exit(main())
