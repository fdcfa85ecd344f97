"""ROS 2 tools open before the fleet: N rclpy participants (one context each) in this process,
each subscribed to /importance_estimate, as `ros2 topic echo` would be.

Usage: many_tools.py N TIMEOUT_S

Prints "ready" once every participant exists, then waits until each one sees the estimator's
writer of /importance_estimate (`count_publishers`, what `ros2 topic info` shows) and has read
an estimate with a measured (positive) cell, or TIMEOUT_S. Prints one JSON line: per tool, the
publishers seen, the estimates read and the largest value of the last one. Exits 0 when every
tool sees the publisher and has read a measured estimate, else 1.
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
        seen = {"publishers": 0, "estimates": 0, "max": None}

        def on_estimate(m, seen=seen):
            seen["estimates"] += 1
            seen["max"] = max(m.data) if len(m.data) else None

        node.create_subscription(Float32MultiArray, "/importance_estimate", on_estimate,
                                 latched(1))
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        tools.append((executor, node, seen))
    print("ready", flush=True)

    def measured(s):
        return s["max"] is not None and s["max"] > 0

    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        for executor, node, seen in tools:
            executor.spin_once(timeout_sec=0.01)
            seen["publishers"] = node.count_publishers("/importance_estimate")
        if all(s["publishers"] > 0 and measured(s) for _, _, s in tools):
            break
    report = [s for _, _, s in tools]
    print(json.dumps(report), flush=True)
    ok = all(s["publishers"] > 0 and measured(s) for s in report)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
