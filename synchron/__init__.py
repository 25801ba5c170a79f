"""The top floor: the ``synchron`` command line, gathering every subcommand
(:mod:`synchron.cli`); ``python -m synchron`` runs it."""
