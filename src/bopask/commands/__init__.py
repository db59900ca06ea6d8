"""CLI commands, one module each; `bopask.cli` imports them all. Heavy imports stay inside functions."""
