"""Reads the served controller with SDU's ur_rtde RTDEReceiveInterface for about a second.

Prints one JSON object: the samples (timestamp, actual_q, actual_TCP_pose) at each new
timestamp, and the client's own figures. Usage: ur_rtde_receive.py HOST SECONDS
"""
import json
import sys
import time

import rtde_receive

host, seconds = sys.argv[1], float(sys.argv[2])
r = rtde_receive.RTDEReceiveInterface(host)
samples = []
last = None
end = time.monotonic() + seconds
while time.monotonic() < end:
    t = r.getTimestamp()
    if t != last:
        samples.append({"t": t, "q": r.getActualQ(), "tcp": r.getActualTCPPose()})
        last = t
    time.sleep(0.0005)
print(json.dumps({
    "samples": samples,
    "safety_mode": r.getSafetyMode(),
    "robot_mode": r.getRobotMode(),
    "runtime_state": r.getRuntimeState(),
    "connected": r.isConnected(),
}))
r.disconnect()
