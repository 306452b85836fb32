#!/usr/bin/env python
"""python scripts/ship_selector_cells.py [options] in a checkout (the program is parkoursafe/cli/ship_selector_cells.py)."""

import sys

from parkoursafe.cli.ship_selector_cells import cli

if __name__ == "__main__":
  sys.exit(cli())
