"""A dozen ROS 2 tools open before the fleet: N rclpy participants (one context each, as N
`ros2 topic echo` processes would be), each subscribed to /importance_estimate.

Usage: many_tools.py N TIMEOUT_S

Prints "ready" once every participant exists, then waits until each one has read an estimate
with a measured (positive) cell, or TIMEOUT_S. Prints one JSON line: per tool, the estimates
read and the largest value of the last one. Exits 1 when a tool read none.
Run it with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST so nothing leaves the machine.
"""

import json
import os
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float32MultiArray

from probe_common import latched


def main():
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        print("many_tools: FAIL: refusing to run without ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
        sys.exit(1)
    n, timeout = int(sys.argv[1]), float(sys.argv[2])
    tools = []
    for i in range(n):
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node(f"tool_{i}", context=ctx)
        seen = {"estimates": 0, "max": None}

        def on_estimate(m, seen=seen):
            seen["estimates"] += 1
            seen["max"] = max(m.data) if len(m.data) else None

        node.create_subscription(Float32MultiArray, "/importance_estimate", on_estimate,
                                 latched(1))
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        tools.append((executor, seen))
    print("ready", flush=True)
    t0 = time.monotonic()
    done = lambda: all(s["max"] is not None and s["max"] > 0 for _, s in tools)
    while not done() and time.monotonic() - t0 < timeout:
        for executor, _ in tools:
            executor.spin_once(timeout_sec=0.01)
    print(json.dumps([s for _, s in tools]), flush=True)
    sys.exit(0 if done() else 1)


if __name__ == "__main__":
    main()
