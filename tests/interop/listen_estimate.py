"""A real ROS 2 peer (rclpy, Fast DDS) reads the fleet's importance estimate.

Usage: listen_estimate.py ROWS COLS CELL_SIZE_M LAND_CELLS TIMEOUT_S

Subscribes to /importance_estimate (std_msgs/Float32MultiArray), /importance_estimate/grid and
the idleness grids /idleness/asv/grid and /idleness/total/grid (nav_msgs/OccupancyGrid), all
reliable + transient local, as a late joiner, and checks shape,
dimension labels and strides, value range, frame, resolution, origin and the land cells.
Prints one JSON line with what it saw; exits 1 with the reason on any failure.
Run it with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST so nothing leaves the machine.
"""

import json
import math
import os
import sys
import time

import rclpy
from nav_msgs.msg import OccupancyGrid
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float32MultiArray


def fail(why):
    print(f"listen_estimate: FAIL: {why}", flush=True)
    sys.exit(1)


def main():
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        fail("refusing to run without ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
    rows, cols, cell, land, timeout = (int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]),
                                       int(sys.argv[4]), float(sys.argv[5]))
    rclpy.init()
    node = rclpy.create_node("interop_listener")
    latched = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST, depth=1)
    got = {}
    t0 = time.monotonic()

    def on_array(m):
        got.setdefault("array_s", time.monotonic() - t0)
        got["arrays"] = got.get("arrays", 0) + 1
        got["array"] = m

    def on_grid(m):
        got.setdefault("grid_s", time.monotonic() - t0)
        got["grid"] = m

    node.create_subscription(Float32MultiArray, "/importance_estimate", on_array, latched)
    node.create_subscription(OccupancyGrid, "/importance_estimate/grid", on_grid, latched)
    for which in ("asv", "total"):
        node.create_subscription(OccupancyGrid, f"/idleness/{which}/grid",
                                 lambda m, w=which: got.__setitem__(f"idleness_{w}", m), latched)
    wanted = ("array", "grid", "idleness_asv", "idleness_total")
    while any(k not in got for k in wanted) and time.monotonic() - t0 < timeout:
        rclpy.spin_once(node, timeout_sec=0.1)
    if "array" not in got:
        fail(f"no /importance_estimate within {timeout} s")
    # A late joiner may first get older history; the fleet keeps publishing, so listen on.
    end = time.monotonic() + 1.5
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    for k in wanted[1:]:
        if k not in got:
            fail(f"no {k} grid within {timeout} s")

    a = got["array"]
    dims = [(d.label, d.size, d.stride) for d in a.layout.dim]
    if dims != [("rows", rows, rows * cols), ("cols", cols, cols)]:
        fail(f"dims {dims}")
    if a.layout.data_offset != 0 or len(a.data) != rows * cols:
        fail(f"offset {a.layout.data_offset}, {len(a.data)} values")
    bad = [v for v in a.data if not (math.isfinite(v) and 0.0 <= v <= 1.0)]
    if bad:
        fail(f"{len(bad)} values outside [0, 1], e.g. {bad[:3]}")

    g = got["grid"]
    if g.header.frame_id != "map":
        fail(f"frame {g.header.frame_id!r}")
    if (g.info.width, g.info.height) != (cols, rows) or len(g.data) != rows * cols:
        fail(f"grid {g.info.width}x{g.info.height} with {len(g.data)} cells")
    if abs(g.info.resolution - cell) > 1e-3:
        fail(f"resolution {g.info.resolution}, expected {cell}")
    o = g.info.origin
    if (o.position.x, o.position.y, o.orientation.w) != (0.0, 0.0, 1.0):
        fail(f"origin {o}")
    unknown = sum(1 for v in g.data if v == -1)
    if unknown != land or any(v < -1 or v > 100 for v in g.data):
        fail(f"{unknown} unknown cells, expected {land} land cells")
    for which in ("idleness_asv", "idleness_total"):
        i = got[which]
        if i.header.frame_id != "map" or (i.info.width, i.info.height) != (cols, rows):
            fail(f"{which}: frame {i.header.frame_id!r}, {i.info.width}x{i.info.height}")
        if i.info.origin != g.info.origin or abs(i.info.resolution - cell) > 1e-3:
            fail(f"{which}: not laid out as the estimate's grid")
        unknown = sum(1 for v in i.data if v == -1)
        if unknown != land or any(v < -1 or v > 100 for v in i.data):
            fail(f"{which}: {unknown} unknown cells, expected {land} land cells")
    nonzero = sum(1 for v in a.data if v > 0)
    if nonzero == 0:
        fail("the estimate is still empty: is the fleet running?")
    print(json.dumps({"array_s": round(got["array_s"], 3), "grid_s": round(got["grid_s"], 3),
                      "estimates": got["arrays"], "max": max(a.data), "nonzero": nonzero}),
          flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
