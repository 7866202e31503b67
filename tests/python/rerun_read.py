"""Reads a Rerun recording (.rrd) with the third-party rerun-sdk and prints it as JSON, for
tests/rerun_sink.rs: the recordings in the file, and per entity path of the first recording
its rows (one per log call) in time order, each with its event time in µs (the timeline
`event_time`; null for static rows) and its components' values. Image and depth buffers are
given as their byte count, or in full with --buffers.

Usage: rerun_read.py FILE.rrd [--buffers]
"""

import json
import sys

import pyarrow as pa
import rerun.experimental as rrx

TIMELINE = "event_time"


def kind(field):
    meta = field.metadata or {}
    return meta.get(b"rerun:kind", b"").decode()


def value(name, column, row, buffers):
    v = column[row].as_py()
    if name.endswith(":buffer") and not buffers:
        return None if v is None else sum(len(b) for b in v)
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, list):
        return [list(x) if isinstance(x, (bytes, bytearray)) else x for x in v]
    return v


def main(path, buffers):
    reader = rrx.RrdReader(path)
    recordings = [
        {"application_id": r.application_id, "recording_id": r.recording_id}
        for r in reader.recordings()
    ]
    entities = {}
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        fields = batch.schema
        times = None
        if TIMELINE in fields.names:
            times = batch.column(TIMELINE).cast(pa.int64()).to_pylist()
        data = [f.name for f in fields if kind(f) == "data"]
        rows = entities.setdefault(chunk.entity_path, [])
        for i in range(batch.num_rows):
            t_ns = None if times is None else times[i]
            components = {}
            for name in data:
                v = value(name, batch.column(name), i, buffers)
                if v is not None:
                    components[name] = v
            rows.append({
                "t_us": None if t_ns is None else t_ns // 1000,
                "static": chunk.is_static,
                "components": components,
            })
    for rows in entities.values():
        rows.sort(key=lambda r: (-1 if r["t_us"] is None else r["t_us"]))
    json.dump({"recordings": recordings, "entities": entities}, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1], "--buffers" in sys.argv[2:])
