#!/usr/bin/env python3
"""Summarises the grasp records of experiment logs (stdout of `flowgrasp run` with the
graphs' JSON-lines sinks) as the paper's tables: per experiment the means of e_gp (cm),
e_gr (deg), SS (success rate), D_P (cm), D_R (deg), Q_G, over every grasp attempt of
every seed, plus objects placed / skipped. Writes summary.csv beside the logs and prints
Markdown. Usage: grasp_table.py DIR"""
import csv, glob, json, os, re, sys
from collections import defaultdict

d = sys.argv[1] if len(sys.argv) > 1 else "out/experiments"
rows = defaultdict(lambda: {"grasps": [], "seeds": set(), "skips": 0, "runs": 0, "placed": 0, "objects": 0})
for path in sorted(glob.glob(os.path.join(d, "*_seed*.jsonl"))):
    m = re.match(r"(.+)_seed(\d+)\.jsonl$", os.path.basename(path))
    if not m:
        continue
    key = m.group(1)
    r = rows[key]
    r["seeds"].add(int(m.group(2)))
    r["runs"] += 1
    for line in open(path):
        try:
            data = json.loads(line).get("data")
        except ValueError:
            continue
        if not isinstance(data, dict):
            continue
        if data.get("type") == "grasp":
            r["grasps"].append(data)
        elif data.get("type") == "skip":
            r["skips"] += 1
        elif data.get("type") == "sequence_done":
            r["placed"] += data.get("placed", 0)
            r["objects"] += data.get("objects", 0)

fields = ["experiment", "seeds", "grasps", "e_gp_cm", "e_gr_deg", "SS", "D_P_cm", "D_R_deg", "Q_G", "placed", "skipped"]
out = []
for key, r in sorted(rows.items()):
    g = r["grasps"]
    mean = lambda f: sum(f(x) for x in g) / len(g) if g else float("nan")
    out.append({
        "experiment": key, "seeds": len(r["seeds"]), "grasps": len(g),
        "e_gp_cm": mean(lambda x: x["e_gp_cm"]), "e_gr_deg": mean(lambda x: x["e_gr_deg"]),
        "SS": mean(lambda x: 1.0 if x["success"] else 0.0), "D_P_cm": mean(lambda x: x["d_p_cm"]),
        "D_R_deg": mean(lambda x: x["d_r_deg"]), "Q_G": mean(lambda x: x["q_g"]),
        "placed": r["placed"], "skipped": r["skips"],
    })
with open(os.path.join(d, "summary.csv"), "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=fields)
    w.writeheader()
    w.writerows(out)
fmt = lambda v: f"{v:.3f}" if isinstance(v, float) else str(v)
print("| " + " | ".join(fields) + " |")
print("|" + "---|" * len(fields))
for row in out:
    print("| " + " | ".join(fmt(row[k]) for k in fields) + " |")
