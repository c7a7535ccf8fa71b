"""``python -m models.ucav SCENARIO.toml``: see `models.ucav.run`."""

import sys

from .run import main

sys.exit(main())
