"""What the rclpy probes of tests/interop share: the QoS of the fleet's latched and sensor
topics, and a sender of NaN water samples as asv_0 (a bad input every node must refuse)."""

import math
import time

from hetpatrol_msgs.msg import WaterSample
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def latched(depth):
    """Reliable, transient local, keep last `depth`: what the fleet's map, sensor and log
    topics offer."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST, depth=depth)


class NanSamples:
    """Publishes a water sample of asv_0 with NaN position and value every half second,
    sequences from `first`; `sent` counts them."""

    def __init__(self, node, first):
        self.node = node
        self.pub = node.create_publisher(WaterSample, "/asv_0/water_sample", latched(1000))
        self.first = first
        self.sent = 0
        self.next = 0.0

    def tick(self):
        if time.monotonic() < self.next:
            return
        s = WaterSample()
        s.header.frame_id = "map"
        s.header.stamp = self.node.get_clock().now().to_msg()
        s.agent_id = "asv_0"
        s.latitude = math.nan
        s.longitude = math.nan
        s.value = math.nan
        s.sequence = self.first + self.sent
        self.sent += 1
        self.pub.publish(s)
        self.next = time.monotonic() + 0.5
