"""Finds the installed hetpatrol package as `ros2 run` does, with the ROS 2 Python tools.

Usage: find_package.py NODE [NODE ...]   (AMENT_PREFIX_PATH names the install prefix)

Validates share/hetpatrol/package.xml with catkin_pkg (the parser colcon and rosdep use),
finds the package in the ament index (ament_index_python), and each NODE's executable where
ros2run looks for it: <prefix>/lib/<package>/<executable>. Prints one JSON line; exits 1
with the reason on a failure.
"""

import json
import os
import sys

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from catkin_pkg.package import parse_package


def fail(why):
    print(f"find_package: FAIL: {why}", flush=True)
    sys.exit(1)


def main():
    prefix = get_package_prefix("hetpatrol")
    share = get_package_share_directory("hetpatrol")
    pkg = parse_package(os.path.join(share, "package.xml"))
    pkg.validate()
    if pkg.name != "hetpatrol":
        fail(f"package.xml names {pkg.name}")
    found = {}
    for node in sys.argv[1:]:
        exe = os.path.join(prefix, "lib", "hetpatrol", node)
        if not (os.path.isfile(exe) and os.access(exe, os.X_OK)):
            fail(f"{exe} is not an executable")
        found[node] = exe
    depends = sorted(d.name for d in pkg.exec_depends)
    print(json.dumps({"prefix": prefix, "version": pkg.version, "exec_depends": depends,
                      "executables": found}))


if __name__ == "__main__":
    main()
