"""dv-processing's BackgroundActivityNoiseFilter as a flowgrasp operator, unchanged: the
batch (already in dv-processing's layout) goes into an EventStore, and the filter's output
EventStore is returned as it is. tests/python_operator.rs checks it against flowgrasp's
noise.background_activity event for event.
"""

import datetime

import dv_processing as dv


class BackgroundActivity:
    inputs = {"in": "events"}
    outputs = {"events": "events"}

    def __init__(self, width, height, duration_us=2000):
        self.filter = dv.noise.BackgroundActivityNoiseFilter(
            (width, height),
            backgroundActivityDuration=datetime.timedelta(microseconds=duration_us),
        )

    def process(self, events):
        store = dv.EventStore()
        push = store.push_back
        for t, x, y, p in events.tolist():
            push(t, x, y, bool(p))
        self.filter.accept(store)
        return self.filter.generateEvents()
