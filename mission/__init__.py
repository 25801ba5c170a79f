"""The architecture: TOM-P, LOP-P, Synchron, the simulated world it runs in, records and the CLI."""
