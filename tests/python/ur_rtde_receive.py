"""Reads the served controller with SDU's ur_rtde RTDEReceiveInterface for about a second.

Prints one JSON object: the samples (timestamp, actual_q, actual_TCP_pose) at each new
timestamp, and the client's own figures. Usage: ur_rtde_receive.py HOST SECONDS
"""
import json
import sys

import rtde_receive
from ur_sampling import sample_while

host, seconds = sys.argv[1], float(sys.argv[2])
r = rtde_receive.RTDEReceiveInterface(host)
samples = sample_while(r, seconds)
print(json.dumps({
    "samples": samples,
    "safety_mode": r.getSafetyMode(),
    "robot_mode": r.getRobotMode(),
    "runtime_state": r.getRuntimeState(),
    "connected": r.isConnected(),
}))
r.disconnect()
