"""``python -m pm2e_pin`` is the ``pm2e`` command."""
import sys

from .cli import main

sys.exit(main())
