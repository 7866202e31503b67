"""Drives the served controller with SDU's ur_rtde RTDEControlInterface (unchanged) and
reads it back with RTDEReceiveInterface; prints one JSON object with what happened.

Usage: ur_rtde_control.py HOST SCENARIO, SCENARIO one of:
  movel   moveL (asynchronous) 10 cm down and 5 cm aside, sampled on the way, then a
          blocking moveL back
  speedl  speedL(xd, a, t=1) then the displacement once at rest
  stopl   a long speedL, stopL after 0.5 s, then the drift over 0.3 s
  limits  moveJ beyond the elbow limit, the safety mode, the dashboard unlock
  drop    a long speedL, then the process exits without stopping (the server must stop)
"""
import json
import sys
import time

import dashboard_client
import rtde_control
import rtde_receive
from ur_sampling import sample_while

host, scenario = sys.argv[1], sys.argv[2]
out = {"scenario": scenario}
r = rtde_receive.RTDEReceiveInterface(host)
c = rtde_control.RTDEControlInterface(host)
out["program_running"] = c.isProgramRunning()


def settle(seconds):
    time.sleep(seconds)
    return r.getActualTCPPose()


if scenario == "movel":
    start = r.getActualTCPPose()
    target = list(start)
    target[0] += 0.05
    target[1] -= 0.05
    target[2] -= 0.10
    out["start"] = start
    out["target"] = target
    # Asynchronous: returns at once, the path is sampled while the arm moves.
    out["ok_async"] = c.moveL(target, 0.25, 1.2, True)
    out["samples"] = sample_while(r, 1.2)
    out["reached"] = r.getActualTCPPose()
    # Blocking: returns when the controller reports the move done.
    t0 = time.monotonic()
    out["ok_back"] = c.moveL(start, 0.25, 1.2)
    out["seconds_back"] = time.monotonic() - t0
    out["back"] = r.getActualTCPPose()
elif scenario == "speedl":
    start = r.getActualTCPPose()
    xd = [0.0, 0.1, 0.0, 0.0, 0.0, 0.0]
    out["ok"] = c.speedL(xd, 0.5, 1.0)
    time.sleep(1.0)
    # At rest once the ramp down is over (later on a loaded machine).
    deadline = time.monotonic() + 5.0
    while any(abs(v) > 1e-9 for v in r.getActualTCPSpeed()) and time.monotonic() < deadline:
        time.sleep(0.01)
    out["start"] = start
    out["end"] = r.getActualTCPPose()
    out["speed_at_end"] = r.getActualTCPSpeed()
elif scenario == "stopl":
    c.speedL([0.0, -0.1, 0.0, 0.0, 0.0, 0.0], 0.5, 10.0)
    time.sleep(0.5)
    out["speed_before"] = r.getActualTCPSpeed()
    c.stopL(2.0)
    stopped = r.getActualTCPPose()
    out["speed_after"] = r.getActualTCPSpeed()
    out["drift"] = [a - b for a, b in zip(settle(0.3), stopped)]
elif scenario == "limits":
    q = r.getActualQ()
    beyond = list(q)
    beyond[2] = 3.5
    out["ok"] = c.moveJ(beyond, 1.0, 1.0)
    time.sleep(0.05)
    out["q_before"] = q
    out["q_after"] = r.getActualQ()
    out["safety_mode_stopped"] = r.getSafetyMode()
    out["protective_stopped"] = r.isProtectiveStopped()
    d = dashboard_client.DashboardClient(host)
    d.connect()
    out["safety_status_text"] = d.safetystatus()
    d.unlockProtectiveStop()
    time.sleep(0.05)
    out["safety_mode_unlocked"] = r.getSafetyMode()
    out["protective_stopped_after"] = r.isProtectiveStopped()
    d.disconnect()
elif scenario == "drop":
    c.speedL([0.0, 0.05, 0.0, 0.0, 0.0, 0.0], 0.5, 30.0)
    time.sleep(0.4)
    out["speed_before_drop"] = r.getActualTCPSpeed()
    print(json.dumps(out), flush=True)
    # Exit at once, without stopL or disconnect: the sockets close with the process.
    import os
    os._exit(0)
else:
    raise SystemExit(f"unknown scenario {scenario}")

c.stopScript()
c.disconnect()
r.disconnect()
print(json.dumps(out))
