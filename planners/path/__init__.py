"""Path planners (LOP-P): fly one leg fast and safely through currents, coast and obstacles."""
