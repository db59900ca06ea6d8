"""Question-answer records: object descriptions, wording, per-type builders, `generate` and `ask`."""
