"""``python -m synchron ...``: the ``synchron`` command line."""
from synchron.cli import entry

entry()
