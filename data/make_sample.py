"""Writes sample.txt: one second of synthetic DAVIS346 events in the RPG text format.

A vertical bar 20 px wide crosses the sensor left to right at 300 px/s: its leading edge
gives ON events, its trailing edge OFF events, plus uniform background noise. Seeded, so the
file is the same on every run: `python3 data/make_sample.py > data/sample.txt`.
"""
import random

rng = random.Random(7)
events = []
for step in range(1000):  # one column crossing per ~3.3 ms
    t0 = step * 1000  # µs
    lead = int(20 + step * 0.3)
    for x, p in ((lead, 1), (lead - 20, 0)):
        if 0 <= x < 346:
            for y in range(40, 220, 6):
                events.append((t0 + rng.randrange(1000), x, y + rng.randrange(6), p))
    for _ in range(3):
        events.append((t0 + rng.randrange(1000), rng.randrange(346), rng.randrange(260), rng.randrange(2)))
events.sort(key=lambda e: e[0])
for t, x, y, p in events:
    print(f"{t // 1_000_000}.{t % 1_000_000:06d}000 {x} {y} {p}")
