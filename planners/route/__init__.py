"""Route planners (TOM-P): choose an ordered route that collects the most weight in the time budget."""
