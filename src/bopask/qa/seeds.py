"""Seeds derived from (config seed, stable keys), so that every unit's randomness is independent of the
order units run in: same seed and key → same numbers, on any machine."""

from __future__ import annotations

import zlib

import numpy as np


def derive_seed(seed: int, *keys: object) -> int:
    """A 32-bit seed from the config seed and keys (strings or ints), stable across runs and platforms."""
    crc = zlib.crc32("/".join(str(k) for k in keys).encode("utf-8"))
    return int(np.random.SeedSequence([int(seed), crc]).generate_state(1)[0])


def rng_for(seed: int, *keys: object) -> np.random.Generator:
    """A generator seeded with `derive_seed(seed, *keys)`."""
    return np.random.default_rng(derive_seed(seed, *keys))
