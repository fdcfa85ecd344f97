"""Reads an MCAP recording with mcap-ros2-support (PyPI), as a ROS 2 tool would.

Usage: read_bag.py FILE.mcap

Decodes every message with the ros2msg schema the file carries (no message packages needed)
and prints one JSON object: per topic its schema name and how many messages decoded, the
profile, and the data of the last /importance_estimate. Exits 1 with the reason when a
message does not decode.
"""

import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main():
    path = sys.argv[1]
    topics = {}
    last_estimate = None
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        profile = reader.get_header().profile
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            t = topics.setdefault(channel.topic, {"type": schema.name, "decoded": 0})
            t["decoded"] += 1
            if channel.topic == "/importance_estimate":
                dims = [(d.label, d.size) for d in decoded.layout.dim]
                last_estimate = {"dims": dims, "data": [float(x) for x in decoded.data]}
            elif channel.topic == "/tf" and not decoded.transforms:
                print(f"read_bag: FAIL: an empty /tf message", flush=True)
                sys.exit(1)
    print(json.dumps({"profile": profile, "topics": topics, "last_estimate": last_estimate}))


if __name__ == "__main__":
    try:
        main()
    except Exception as e:  # any decoding failure is the test's failure
        print(f"read_bag: FAIL: {type(e).__name__}: {e}", flush=True)
        sys.exit(1)
