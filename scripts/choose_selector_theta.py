#!/usr/bin/env python
"""python scripts/choose_selector_theta.py [options] in a checkout: the same as parkoursafe-train selector-theta
[options] (the program is parkoursafe/cli/choose_selector_theta.py)."""

import sys

from parkoursafe.cli.choose_selector_theta import cli

if __name__ == "__main__":
  sys.exit(cli())
