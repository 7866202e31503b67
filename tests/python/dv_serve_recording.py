"""Serves an AEDAT4 recording with dv-processing's NetworkWriter (TCP or a UNIX socket).

Waits for CLIENTS clients, writes every event batch of the recording's event stream (keeping
the writer's queue short: dv-processing drops packets silently when it is full), waits
until the queue is empty and the last bytes are out, then closes. Prints one JSON object:
the events and batches written. Usage:
    dv_serve_recording.py RECORDING (--port P | --socket PATH) [--clients N] [--timeout S]
"""
import argparse
import json
import os
import sys
import time

import dv_processing as dv

parser = argparse.ArgumentParser()
parser.add_argument("recording")
parser.add_argument("--port", type=int)
parser.add_argument("--socket")
parser.add_argument("--clients", type=int, default=1)
parser.add_argument("--timeout", type=float, default=20.0)
args = parser.parse_args()

recording = dv.io.MonoCameraRecording(args.recording)
stream = dv.io.Stream.EventStream(
    0, "events", recording.getCameraName(), recording.getEventResolution()
)
if args.socket:
    writer = dv.io.NetworkWriter(dv.Path(args.socket), stream)
else:
    writer = dv.io.NetworkWriter("127.0.0.1", args.port, stream)
print("serving", file=sys.stderr, flush=True)

end = time.monotonic() + args.timeout
while writer.getClientCount() < args.clients:
    if time.monotonic() > end:
        sys.exit(f"only {writer.getClientCount()} of {args.clients} clients connected")
    time.sleep(0.005)

events = batches = 0
while recording.isRunning():
    batch = recording.getNextEventBatch()
    if batch is None:
        continue
    writer.writeEvents(batch)
    events += len(batch)
    batches += 1
    while writer.getQueuedPacketCount() > 64:
        time.sleep(0.001)
while writer.getQueuedPacketCount() > 0:
    time.sleep(0.001)
# The queue is empty when the packets are handed to the sockets, not yet sent.
time.sleep(0.5)
print(json.dumps({"events": events, "batches": batches}), flush=True)
# Not `del writer`: its destructor waits for the connections to go away while their error
# callback waits for the interpreter lock this thread holds. Exiting closes the sockets.
os._exit(0)
