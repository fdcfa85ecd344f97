"""An rclpy script plays a real boat that joins a running fleet, in wall time.

Usage: real_boat.py MODE AGENT START_LAT START_LON SPEED_MPS VALUE SECONDS

MODE is how the boat talks to its planner:
  mavros  as a MAVROS autopilot: it takes setpoints on <agent>/mavros/setpoint_raw/global
          (mavros_msgs/GlobalPositionTarget) and publishes its position on
          <agent>/mavros/global_position/global (sensor_msgs/NavSatFix, best effort, 5 Hz);
  ros     as a plain ROS 2 vehicle: goals on <agent>/goal/fix (NavSatFix), position on
          <agent>/fix (NavSatFix, best effort, 5 Hz).
Either way it steers straight at the latest setpoint at SPEED_MPS, and its probe publishes a
water sample of VALUE every 0.5 s on <agent>/water_sample at its latitude and longitude.

After SECONDS it prints one JSON line: the distinct setpoints it was given and where it
sampled, both as [lat, lon]. It checks nothing about the fleet itself: the caller does.
Run it with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST so nothing leaves the machine.
"""

import json
import math
import os
import sys
import time

import rclpy
from hetpatrol_msgs.msg import WaterSample
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import NavSatFix, NavSatStatus

# Metres per degree of latitude (mean, WGS-84), good to 0.5 % at any latitude: plenty for
# steering a boat across a test pond.
M_PER_DEG = 111_320.0


def main():
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        print("real_boat: FAIL: refusing to run without ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
        sys.exit(1)
    mode, agent = sys.argv[1], sys.argv[2]
    lat, lon, speed, value, seconds = (float(a) for a in sys.argv[3:8])
    if mode not in ("mavros", "ros"):
        print(f"real_boat: FAIL: unknown mode {mode!r}")
        sys.exit(1)
    rclpy.init()
    node = rclpy.create_node("boat", namespace="/" + agent)
    best_effort = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.VOLATILE,
                             history=HistoryPolicy.KEEP_LAST, depth=10)
    reliable = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE,
                          history=HistoryPolicy.KEEP_LAST, depth=10)
    setpoints = []
    target = {}

    def on_target(lat_deg, lon_deg):
        if not (math.isfinite(lat_deg) and math.isfinite(lon_deg)):
            return
        p = [lat_deg, lon_deg]
        if not setpoints or setpoints[-1] != p:
            setpoints.append(p)
        target["p"] = p

    if mode == "mavros":
        from mavros_msgs.msg import GlobalPositionTarget

        def on_setpoint(m):
            position_only = (GlobalPositionTarget.IGNORE_VX | GlobalPositionTarget.IGNORE_VY
                             | GlobalPositionTarget.IGNORE_VZ | GlobalPositionTarget.IGNORE_AFX
                             | GlobalPositionTarget.IGNORE_AFY | GlobalPositionTarget.IGNORE_AFZ)
            if m.type_mask & position_only != position_only:
                print(f"real_boat: FAIL: setpoint type mask {m.type_mask:#x} is not a position target")
                sys.exit(1)
            on_target(m.latitude, m.longitude)

        node.create_subscription(GlobalPositionTarget, "mavros/setpoint_raw/global", on_setpoint,
                                 reliable)
        fix_pub = node.create_publisher(NavSatFix, "mavros/global_position/global", best_effort)
    else:
        node.create_subscription(NavSatFix, "goal/fix",
                                 lambda m: on_target(m.latitude, m.longitude), reliable)
        fix_pub = node.create_publisher(NavSatFix, "fix", best_effort)
    sample_pub = node.create_publisher(WaterSample, "water_sample", reliable)

    samples = []
    seq = 0
    t0 = last = last_sample = time.monotonic()
    while time.monotonic() - t0 < seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        dt, last = now - last, now
        if "p" in target:
            # Flat-earth steering toward the setpoint.
            north = (target["p"][0] - lat) * M_PER_DEG
            east = (target["p"][1] - lon) * M_PER_DEG * math.cos(math.radians(lat))
            dist = math.hypot(north, east)
            step = min(dist, speed * dt)
            if dist > 1e-9:
                lat += north / dist * step / M_PER_DEG
                lon += east / dist * step / (M_PER_DEG * math.cos(math.radians(lat)))
        stamp = node.get_clock().now().to_msg()
        fix = NavSatFix()
        fix.header.stamp, fix.header.frame_id = stamp, agent + "/base_link"
        fix.status.status, fix.status.service = NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS
        fix.latitude, fix.longitude, fix.altitude = lat, lon, 0.0
        fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        fix_pub.publish(fix)
        if now - last_sample >= 0.5:
            last_sample = now
            s = WaterSample()
            s.header.stamp, s.header.frame_id = stamp, "map"
            s.agent_id = agent
            s.latitude, s.longitude = lat, lon
            s.value, s.sequence = value, seq
            seq += 1
            sample_pub.publish(s)
            samples.append([lat, lon])
        # 5 Hz position reports.
        end = now + 0.2
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"setpoints": setpoints, "samples": samples}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
