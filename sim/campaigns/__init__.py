"""The campaign machinery: seeded trials, executors, trials.csv, summaries and plots."""

__all__: list[str] = []
