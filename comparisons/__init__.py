"""Planner comparison suites, runner, statistics, plots and result store."""
