"""``python -m reflow.examples``: the list of examples."""

from . import __doc__ as listing

print(listing)
