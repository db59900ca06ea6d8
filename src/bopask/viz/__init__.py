"""Seeing the data: record overlays (PNG), dataset statistics and plots, the offline HTML report."""
