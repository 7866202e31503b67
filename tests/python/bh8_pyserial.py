"""Talks to a BH8 hand's serial line with pyserial: a pty path, or socket://host:port
(pyserial's own TCP transport, as for a serial-to-TCP bridge). Sends each command line
with a CR, reads up to the "=> " prompt and prints the raw replies as JSON, so that the
framing is checked by a serial client nobody here wrote.

usage: bh8_pyserial.py URL_OR_PATH LINE...
"""

import json
import sys

import serial

PROMPT = b"=> "


def main():
    target, lines = sys.argv[1], sys.argv[2:]
    if target.startswith("socket://"):
        port = serial.serial_for_url(target, timeout=10)
    else:
        port = serial.Serial(target, 9600, timeout=10)
    port.reset_input_buffer()
    replies = []
    for line in lines:
        port.write(line.encode("ascii") + b"\r")
        reply = port.read_until(PROMPT)
        if not reply.endswith(PROMPT):
            print(json.dumps({"error": f"no prompt after {line!r}", "got": reply.decode("latin-1")}))
            sys.exit(1)
        replies.append(reply.decode("latin-1"))
    port.close()
    print(json.dumps({"replies": replies}))


main()
