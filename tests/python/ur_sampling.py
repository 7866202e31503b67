"""Samples an RTDEReceiveInterface: one sample at each new controller timestamp."""
import time


def sample_while(receive, seconds, poll_s=0.0005):
    samples, last = [], None
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        t = receive.getTimestamp()
        if t != last:
            samples.append({"t": t, "q": receive.getActualQ(), "tcp": receive.getActualTCPPose()})
            last = t
        time.sleep(poll_s)
    return samples
