"""The date splits and the pools stage's defaults, import-light so the CLI can show them.

The order of SPLITS matters: per-split random streams are derived from its index.
"""

from __future__ import annotations

SPLITS = ("train", "val", "test")
DEFAULT_START = "2017-02-15"
DEFAULT_DAYS = 540
DEFAULT_FRACTIONS = (0.6, 0.2, 0.2)
WITHOUT_ITEMS_POLICIES = ("median", "drop")
