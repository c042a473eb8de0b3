"""augment.perf: performances (blend weights over time) — Live Link import, storage, splits, mesh fitting."""

from .livelink import import_take, load_shared_takes, map_to_rig, read_live_link_csv
from .performance import (Performance, clamp_weights, load_performances, random_window, save_performances,
                          split_at_gaps, split_by_take)

__all__ = ["Performance", "clamp_weights", "import_take", "load_performances", "load_shared_takes", "map_to_rig",
           "random_window", "read_live_link_csv", "save_performances", "split_at_gaps", "split_by_take"]
