"""``python -m mtb_mbs.cli ...``: the same as the console script `mtb-mbs`."""
import sys

from mtb_mbs.cli.app import main

sys.exit(main())
