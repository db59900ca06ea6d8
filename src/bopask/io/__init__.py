"""Readers at the edge: BOP datasets, object models, single RGB-D captures."""
