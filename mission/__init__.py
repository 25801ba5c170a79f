"""The architecture: TOM-P, LOP-P, Synchron, the simulated world it runs in, records, and the
subcommands that run them (gathered into the command line by :mod:`synchron.cli`)."""
