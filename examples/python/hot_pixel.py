"""A hot-pixel filter in NumPy for flowgrasp's `python` operator.

A hot pixel fires far more often than the scene explains. Per tumbling window of event time
(window_us), a pixel keeps its first max_events events and loses the rest: the semantics of
examples/custom_operator.rs, vectorised over each batch.
"""

import numpy as np


class HotPixelFilter:
    inputs = {"in": "events"}
    outputs = {"events": "events", "records": "records"}

    def __init__(self, width=346, height=260, window_us=100_000, max_events=20):
        self.width = width
        self.window_us = window_us
        self.max_events = max_events
        self.counts = np.zeros(width * height, dtype=np.int64)
        self.window = None
        self.dropped = 0

    def process(self, events):
        """events: dv-processing's structured array; returns a boolean mask (True = keep)."""
        keep = np.ones(len(events), dtype=bool)
        windows = events["timestamp"] // self.window_us
        # The batch may span windows: count each window's part on its own.
        starts = np.r_[0, np.flatnonzero(np.diff(windows)) + 1, len(events)]
        for begin, end in zip(starts[:-1], starts[1:]):
            if windows[begin] != self.window:
                self.window = windows[begin]
                self.counts[:] = 0
            part = events[begin:end]
            pixels = part["y"].astype(np.int64) * self.width + part["x"]
            keep[begin:end] = self.counts[pixels] + _occurrence(pixels) < self.max_events
            np.add.at(self.counts, pixels, 1)
        self.dropped += int(len(events) - keep.sum())
        return keep

    def on_end(self):
        return {"dropped": self.dropped}


def _occurrence(values):
    """For each element, how many equal elements come before it."""
    order = np.argsort(values, kind="stable")
    ranked = values[order]
    group_starts = np.r_[0, np.flatnonzero(np.diff(ranked)) + 1]
    sizes = np.diff(np.r_[group_starts, len(ranked)])
    rank = np.arange(len(ranked)) - np.repeat(group_starts, sizes)
    occurrence = np.empty_like(rank)
    occurrence[order] = rank
    return occurrence
