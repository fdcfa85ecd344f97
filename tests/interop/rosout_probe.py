"""A real ROS 2 peer (rclpy, Fast DDS) reads the fleet's /rosout.

Usage: rosout_probe.py TIMEOUT_S

Publishes a water sample with a NaN value as asv_0 until the estimator's refusal of it comes
back on /rosout (rcl_interfaces/Log), as rqt_console or `ros2 topic echo /rosout` would see it.
Prints one JSON line: the loggers heard and the estimator's record; exits 1 with the reason on
a failure. Run it with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST so nothing leaves the machine.
"""

import json
import os
import sys
import time

import rclpy
from rcl_interfaces.msg import Log
from probe_common import NanSamples, latched


def fail(why):
    print(f"rosout_probe: FAIL: {why}", flush=True)
    sys.exit(1)


def main():
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        fail("refusing to run without ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
    timeout = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("rosout_probe")
    heard = {}
    refusal = {}

    def on_log(m):
        heard[m.name] = heard.get(m.name, 0) + 1
        if m.name == "estimator" and "rejected" in m.msg and not refusal:
            refusal.update(level=m.level, msg=m.msg, file=m.file, line=m.line,
                           function=m.function, stamp=m.stamp.sec + m.stamp.nanosec * 1e-9)

    node.create_subscription(Log, "/rosout", on_log, latched(1000))
    bad = NanSamples(node, 1_000_000)
    t0 = time.monotonic()
    while not refusal and time.monotonic() - t0 < timeout:
        bad.tick()
        rclpy.spin_once(node, timeout_sec=0.1)
    if not refusal:
        fail(f"no refusal from the estimator on /rosout within {timeout} s; heard {heard}")
    if refusal["level"] != Log.WARN:
        fail(f"refusal logged at level {refusal['level']}, expected WARN ({Log.WARN})")
    if abs(refusal["stamp"] - time.time()) > 60:
        fail(f"stamp {refusal['stamp']} is not the wall clock")
    print(json.dumps({"heard": heard, "refusal": refusal}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
