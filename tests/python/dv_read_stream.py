"""Reads a DV network event stream with dv-processing's NetworkReader (TCP or UNIX socket).

Connects (trying again until --timeout), reads event batches until the server closes the
stream, --count events have come or --seconds pass, writes every event as "t,x,y,p" lines to OUT and prints one JSON
object: the count, the batches, the stream's resolution and camera name, and whether the
timestamps never went back. Usage:
    dv_read_stream.py OUT (--port P | --socket PATH) [--seconds S] [--count N] [--timeout S]
"""
import argparse
import json
import sys
import time

import dv_processing as dv
import numpy as np

parser = argparse.ArgumentParser()
parser.add_argument("out")
parser.add_argument("--port", type=int)
parser.add_argument("--socket")
parser.add_argument("--seconds", type=float, default=30.0)
parser.add_argument("--count", type=int, help="stop after this many events")
parser.add_argument("--timeout", type=float, default=20.0)
args = parser.parse_args()

end = time.monotonic() + args.timeout
while True:
    try:
        if args.socket:
            reader = dv.io.NetworkReader(dv.Path(args.socket))
        else:
            reader = dv.io.NetworkReader("127.0.0.1", args.port)
        break
    except Exception as e:  # refused: the server is not up yet
        if time.monotonic() > end:
            sys.exit(f"cannot connect: {e}")
        time.sleep(0.02)
print("connected", file=sys.stderr, flush=True)

chunks, batches = [], 0
stop = time.monotonic() + args.seconds
while time.monotonic() < stop:
    batch = reader.getNextEventBatch()
    if batch is None:
        if not reader.isRunning():
            break
        time.sleep(0.0005)
        continue
    batches += 1
    if len(batch) > 0:
        chunks.append(batch.numpy())
        if args.count is not None and sum(len(c) for c in chunks) >= args.count:
            break
events = np.concatenate(chunks) if chunks else np.zeros(0, dtype=[("timestamp", "i8"), ("x", "i2"), ("y", "i2"), ("polarity", "i1")])
t = events["timestamp"].astype(np.int64)
with open(args.out, "w") as f:
    for row in zip(t.tolist(), events["x"].tolist(), events["y"].tolist(), events["polarity"].tolist()):
        f.write("%d,%d,%d,%d\n" % (row[0], row[1], row[2], int(row[3])))
width, height = reader.getEventResolution()
print(json.dumps({
    "count": int(len(t)),
    "batches": batches,
    "width": int(width),
    "height": int(height),
    "camera_name": reader.getCameraName(),
    "monotonic": bool(np.all(np.diff(t) >= 0)) if len(t) else True,
    "first_t": int(t[0]) if len(t) else None,
    "last_t": int(t[-1]) if len(t) else None,
}))
