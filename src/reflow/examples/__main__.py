"""``python -m reflow.examples``: the list of examples."""

import argparse

from . import __doc__ as listing

argparse.ArgumentParser(
    prog="python -m reflow.examples", description=listing, formatter_class=argparse.RawDescriptionHelpFormatter
).parse_args()
print(listing)
