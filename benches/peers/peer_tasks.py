"""The peers' side of benches/peers: one task per process, timed in-process.

    python peer_tasks.py TASK FILE [WIDTH HEIGHT]

prints one JSON line {"cpu_s": ..., "events": ...}: the process CPU time (user + system,
time.process_time) of the work alone, after the imports, and the events it produced. Each
task is what a user of that library would write to do the same work as flowgrasp's graph.
"""

import json
import sys
import time
from datetime import timedelta


def dv_decode(path):
    import dv_processing as dv

    start = time.process_time()
    reader = dv.io.MonoCameraRecording(path)
    events = 0
    while True:
        batch = reader.getNextEventBatch()
        if batch is None:
            break
        events += len(batch)
    return time.process_time() - start, events


def faery_decode(path):
    import faery

    start = time.process_time()
    events = 0
    for chunk in faery.events_stream_from_file(path):
        events += len(chunk)
    return time.process_time() - start, events


def expelliarmus_decode(path, encoding):
    from expelliarmus import Wizard

    start = time.process_time()
    events = len(Wizard(encoding=encoding).read(path))
    return time.process_time() - start, events


def dv_noise_filter(path, width, height):
    """dv-processing's BackgroundActivityNoiseFilter at its defaults (2 ms), on batches read
    beforehand: the filter alone is timed."""
    import dv_processing as dv

    reader = dv.io.MonoCameraRecording(path)
    batches = []
    while True:
        batch = reader.getNextEventBatch()
        if batch is None:
            break
        batches.append(batch)
    noise = dv.noise.BackgroundActivityNoiseFilter(
        (width, height), backgroundActivityDuration=timedelta(milliseconds=2)
    )
    start = time.process_time()
    events = 0
    for batch in batches:
        noise.accept(batch)
        events += len(noise.generateEvents())
    return time.process_time() - start, events


TASKS = {
    "dv.aedat4": lambda a: dv_decode(a[0]),
    "faery.aedat4": lambda a: faery_decode(a[0]),
    "faery.evt2": lambda a: faery_decode(a[0]),
    "faery.evt3": lambda a: faery_decode(a[0]),
    "expelliarmus.evt2": lambda a: expelliarmus_decode(a[0], "evt2"),
    "expelliarmus.evt3": lambda a: expelliarmus_decode(a[0], "evt3"),
    "dv.noise": lambda a: dv_noise_filter(a[0], int(a[1]), int(a[2])),
}

if __name__ == "__main__":
    cpu_s, events = TASKS[sys.argv[1]](sys.argv[2:])
    print(json.dumps({"cpu_s": cpu_s, "events": events}))
