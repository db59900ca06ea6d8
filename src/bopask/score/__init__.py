"""Scoring model answers (SPEC "Scoring"): answer formats and coordinate dialects, lenient parsers,
vectorised metrics, and the `score`, `predict` and `baseline` engines."""
