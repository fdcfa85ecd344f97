"""Reads params files with rcl, as `ros2 run … --ros-args --params-file F …` does.

Usage: read_params.py FILE [FILE …] -- NODE [NODE …]

rclpy.init hands the files to rcl's own YAML parser, which refuses what ROS 2 parameters
cannot hold. Prints one JSON object: for each node name, the parameters a node of that name
declares from them in the root namespace, dotted names as rcl flattens nested maps.
"""
import json
import sys

import rclpy
from rclpy.node import Node


def plain(v):
    if isinstance(v, (list, tuple)) or type(v).__name__ == "array":
        return [plain(x) for x in v]
    return v


def main():
    argv = sys.argv[1:]
    cut = argv.index("--")
    files, nodes = argv[:cut], argv[cut + 1:]
    args = ["--ros-args"]
    for f in files:
        args += ["--params-file", f]
    rclpy.init(args=args)
    out = {}
    try:
        for name in nodes:
            # Declaring every override fails on a value rcl could not type (an empty list).
            node = Node(name, automatically_declare_parameters_from_overrides=True)
            params = node.get_parameters_by_prefix("")
            out[name] = {k: plain(p.value) for k, p in sorted(params.items())}
            node.destroy_node()
    finally:
        rclpy.shutdown()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
