#!/usr/bin/env python3
"""Writes the CDR golden files that msgs/src/cdr_golden.rs compares the Rust structs with.

Each `<package>__<Type>.cdr` is exactly what rclpy's `serialize_message` returns (4-byte
encapsulation header, then little-endian CDR) for the fixture built below. The Rust test builds
the same fixtures, so keep the two in step: change a value here, change it there.

Fast CDR leaves alignment padding uninitialised, so regenerating changes padding bytes; the Rust
test ignores padding and compares every other byte.

Needs rclpy (ROS 2 Kilted) and the interface packages of msgs/ros (hetpatrol_msgs and the
tf2_msgs/mavros_msgs stand-ins) built for Python. scripts/setup-ros-venv puts all of that into
.venv, where it imports without sourcing anything:

    ./scripts/setup-ros-venv
    .venv/bin/python msgs/tests/data/make_golden.py msgs/tests/data

With a ROS install instead, build msgs/ros/hetpatrol_msgs in a colcon workspace, source it and
run the script with that install's python3 (its own tf2_msgs and mavros_msgs are the real ones).
"""

import math
import pathlib
import sys

from rclpy.serialization import serialize_message

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Quaternion, Transform, TransformStamped, Vector3
from hetpatrol_msgs.msg import (AgentReward, DroneSnapshot, FleetMetrics, GoalClaim, LockstepTick,
                                MapDatum, WaterSample)
from mavros_msgs.msg import GlobalPositionTarget
from nav_msgs.msg import OccupancyGrid
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, NavSatFix
from std_msgs.msg import Float32MultiArray, Header, MultiArrayDimension
from tf2_msgs.msg import TFMessage


def header(frame_id="map"):
    return Header(stamp=Time(sec=7, nanosec=250_000_000), frame_id=frame_id)


def fixtures():
    grid = Float32MultiArray()
    grid.layout.dim = [MultiArrayDimension(label="rows", size=2, stride=6),
                       MultiArrayDimension(label="cols", size=3, stride=3)]
    grid.layout.data_offset = 0
    grid.data = [0.0, 0.25, 0.5, 0.75, 1.0, -3.5]

    pose = PoseStamped(header=header())
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = 1.5, -2.25, 0.0
    pose.pose.orientation.z, pose.pose.orientation.w = 0.6, 0.8

    occ = OccupancyGrid(header=header())
    occ.info.map_load_time = Time(sec=1, nanosec=2)
    occ.info.resolution = 5.0
    occ.info.width, occ.info.height = 3, 2
    occ.info.origin.position.x, occ.info.origin.position.y = -10.0, 20.0
    occ.data = [0, 100, -1, 0, 0, 100]

    fix = NavSatFix(header=header("asv_0/base_link"))
    fix.status.status, fix.status.service = 0, 1
    fix.latitude, fix.longitude, fix.altitude = -25.3, -57.1, 63.5
    fix.position_covariance = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 4.0]
    fix.position_covariance_type = 2

    image = Image(header=header("drone_0/camera_optical"), height=2, width=1,
                  encoding="32FC1", is_bigendian=0, step=4,
                  data=bytes([0, 0, 128, 63, 0, 0, 0, 63]))

    tf = TFMessage(transforms=[
        TransformStamped(header=header(), child_frame_id="asv_0/base_link",
                         transform=Transform(translation=Vector3(x=1.5, y=-2.25, z=0.0),
                                             rotation=Quaternion(x=0.0, y=0.0, z=0.6, w=0.8))),
        TransformStamped(header=header(), child_frame_id="drone_0/base_link",
                         transform=Transform(translation=Vector3(x=10.0, y=20.0, z=30.5))),
    ])

    # GlobalPositionTarget::position(stamp, -25.3, -57.1, 1.5) with the ignored fields filled.
    target = GlobalPositionTarget(header=header(""),
                                  coordinate_frame=GlobalPositionTarget.FRAME_GLOBAL_REL_ALT,
                                  type_mask=3576, latitude=-25.3, longitude=-57.1, altitude=1.5,
                                  velocity=Vector3(x=0.5, y=-0.25, z=0.125),
                                  acceleration_or_force=Vector3(x=1.0, y=2.0, z=3.0),
                                  yaw=0.75, yaw_rate=-0.5)

    sample = WaterSample(header=header(), agent_id="asv_0", latitude=-25.3, longitude=-57.1,
                         value=0.75, sequence=7)
    sample.position.x, sample.position.y, sample.position.z = 160.0, 70.0, 0.0

    snapshot = DroneSnapshot(header=header(), agent_id="drone_0", centre_row=16,
                             centre_col=24, side=3, noise_filter="fisheye",
                             values=[0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0],
                             valid=[False, True, True, True, True, True, True, True, True],
                             sequence=1)

    metrics = FleetMetrics(header=header(), event_index=5, sim_time=10.5, coverage=0.25,
                           mean_asv_idleness=0.875, mean_total_idleness=0.75,
                           weighted_idleness=0.375, asvs_online=3, drones_online=1,
                           estimate_mse=0.0625, estimate_rmse=0.25, estimate_w_rmse=math.nan)

    claim = GoalClaim(header=header(), agent_id="asv_1", latitude=-25.36, longitude=-57.35,
                      promised_reward=2.5)
    claim.goal.x, claim.goal.y, claim.goal.z = 412.5, 82.5, 0.0

    tick = LockstepTick(header=header(), agent_ids=["asv_0", "drone_0"], next_sequence=[12, 3])

    datum = MapDatum(header=header(), latitude=-25.37, longitude=-57.37, altitude=64.0,
                     cell_size_m=165.0, rotation=0.25, rows=95, cols=40, georeferenced=True)

    return {
        "std_msgs__Header": header(),
        "std_msgs__Float32MultiArray": grid,
        "geometry_msgs__PoseStamped": pose,
        "nav_msgs__OccupancyGrid": occ,
        "sensor_msgs__NavSatFix": fix,
        "sensor_msgs__Image": image,
        "rosgraph_msgs__Clock": Clock(clock=Time(sec=12, nanosec=500)),
        "tf2_msgs__TFMessage": tf,
        "mavros_msgs__GlobalPositionTarget": target,
        "hetpatrol_msgs__WaterSample": sample,
        "hetpatrol_msgs__DroneSnapshot": snapshot,
        "hetpatrol_msgs__AgentReward": AgentReward(header=header(), agent_id="asv_0",
                                                    reward=1.25, event_index=3),
        "hetpatrol_msgs__FleetMetrics": metrics,
        "hetpatrol_msgs__GoalClaim": claim,
        "hetpatrol_msgs__LockstepTick": tick,
        "hetpatrol_msgs__MapDatum": datum,
    }


def main():
    out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    for name, msg in fixtures().items():
        path = out / f"{name}.cdr"
        path.write_bytes(serialize_message(msg))
        print(f"{path}: {path.stat().st_size} bytes")


if __name__ == "__main__":
    main()
