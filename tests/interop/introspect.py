"""A real ROS 2 peer (rclpy, Fast DDS) looks at the fleet as `ros2 node/topic/param` would.

Usage: introspect.py TIMEOUT_S NODE [NODE ...]

NODE is a fully qualified node name the graph must show (`/estimator`, `/asv_0/asv`). Then:
  - every NODE is in get_node_names_and_namespaces();
  - get_topic_names_and_types() has /importance_estimate and /diagnostics with their types;
  - /estimator's parameter services: list, get, get types, describe; a set of the live
    estimate_period_s is applied (read back, and announced on /parameter_events), a set of the
    read-only `estimator` and of an undeclared name are refused with a reason;
  - a NaN water sample sent as asv_0 shows on /diagnostics as a WARN of the estimator with the
    refusal counted under its topic and reason;
  - the estimator's warning of the refused set comes back on /rosout;
  - /fleet/markers has every vehicle of NODE (its shape and its label, in frame map) and
    /asv_0/path the track of asv_0.
Prints one JSON line of what it saw; exits 1 with the reason on a failure. Run it with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST so nothing leaves the machine.
"""

import json
import os
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path
from visualization_msgs.msg import Marker, MarkerArray
from rcl_interfaces.msg import Log, ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from probe_common import NanSamples, latched


def fail(why):
    print(f"introspect: FAIL: {why}", flush=True)
    sys.exit(1)


def main():
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        fail("refusing to run without ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
    timeout = float(sys.argv[1])
    want_nodes = sys.argv[2:]
    rclpy.init()
    node = rclpy.create_node("introspect")
    t0 = time.monotonic()

    def left():
        return timeout - (time.monotonic() - t0)

    def spin_until(done, what):
        while not done():
            if left() <= 0:
                fail(f"timed out waiting for {what}")
            rclpy.spin_once(node, timeout_sec=0.1)

    def wait(future, what):
        spin_until(future.done, what)
        return future.result()

    # The graph.
    seen = set()

    def nodes_seen():
        seen.clear()
        for name, ns in node.get_node_names_and_namespaces():
            seen.add(ns.rstrip("/") + "/" + name)
        return all(n in seen for n in want_nodes)

    spin_until(nodes_seen, f"nodes {sorted(set(want_nodes) - seen)} in the graph")
    want_topics = {
        "/importance_estimate": "std_msgs/msg/Float32MultiArray",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
        "/rosout": "rcl_interfaces/msg/Log",
    }
    topics = {}

    def topics_seen():
        topics.clear()
        topics.update(dict(node.get_topic_names_and_types()))
        return all(t in topics and ty in topics[t] for t, ty in want_topics.items())

    spin_until(topics_seen, f"topics {want_topics}")

    # Subscriptions first, so nothing of what follows is missed.
    logs = []
    node.create_subscription(
        Log, "/rosout", lambda m: logs.append((m.name, m.level, m.msg)), latched(1000))
    statuses = []
    node.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), 100)
    drawn = {}
    node.create_subscription(MarkerArray, "/fleet/markers",
                             lambda m: drawn.update(markers=m.markers), latched(1))
    node.create_subscription(Path, "/asv_0/path", lambda m: drawn.update(path=m), latched(1))

    # Parameters.
    events = []
    node.create_subscription(ParameterEvent, "/parameter_events", events.append, 1000)
    client = AsyncParameterClient(node, "/estimator")
    spin_until(lambda: client.services_are_ready(), "/estimator's parameter services")
    listed = wait(client.list_parameters(), "list_parameters").result.names
    for n in ("estimator", "estimate_period_s", "use_sim_time", "keep_measured"):
        if n not in listed:
            fail(f"list_parameters lacks {n}: {listed}")
    got = wait(client.get_parameters(["estimator", "estimate_period_s", "use_sim_time"]),
               "get_parameters").values
    if got[0].type != ParameterType.PARAMETER_STRING or got[0].string_value != "miopic":
        fail(f"estimator is {got[0]}, expected the string 'miopic'")
    if got[1].type != ParameterType.PARAMETER_DOUBLE:
        fail(f"estimate_period_s is {got[1]}, expected a double")
    types = wait(client.get_parameter_types(["estimate_period_s", "nope"]),
                 "get_parameter_types").types
    if list(types) != [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_NOT_SET]:
        fail(f"types {list(types)}")
    desc = wait(client.describe_parameters(["estimate_period_s", "estimator"]),
                "describe_parameters").descriptors
    if desc[0].read_only or not desc[1].read_only:
        fail(f"read_only flags {[d.read_only for d in desc]}")
    want_period = got[1].double_value * 2 + 0.125
    res = wait(client.set_parameters([
        Parameter("estimate_period_s", Parameter.Type.DOUBLE, want_period),
        Parameter("estimator", Parameter.Type.STRING, "gp"),
        Parameter("no_such_parameter", Parameter.Type.INTEGER, 3),
    ]), "set_parameters").results
    if not res[0].successful:
        fail(f"the live estimate_period_s was refused: {res[0].reason}")
    if res[1].successful or "read-only" not in res[1].reason:
        fail(f"the read-only estimator: {res[1]}")
    if res[2].successful or "not declared" not in res[2].reason:
        fail(f"an undeclared name: {res[2]}")
    bad = wait(client.set_parameters([
        Parameter("estimate_period_s", Parameter.Type.DOUBLE, -1.0)]), "set_parameters").results
    if bad[0].successful:
        fail("a negative estimate_period_s was accepted")
    back = wait(client.get_parameters(["estimate_period_s", "estimator"]), "get_parameters").values
    if abs(back[0].double_value - want_period) > 1e-12 or back[1].string_value != "miopic":
        fail(f"read back {back[0].double_value} and {back[1].string_value!r}")

    def announced():
        return any(e.node == "/estimator" and any(
            p.name == "estimate_period_s" and abs(p.value.double_value - want_period) < 1e-12
            for p in e.changed_parameters) for e in events)

    spin_until(announced, "the set of estimate_period_s on /parameter_events")
    if any(p.name == "estimator" for e in events for p in e.changed_parameters):
        fail("a refused set was announced on /parameter_events")

    # Diagnostics: a refused sample shows as a WARN with its counter.
    bad = NanSamples(node, 2_000_000)
    counter = "refused /asv_0/water_sample non_finite"
    warned = {}

    def estimator_warns():
        bad.tick()
        for st in statuses:
            values = {kv.key: kv.value for kv in st.values}
            if st.hardware_id == "/estimator" and st.level == DiagnosticStatus.WARN \
                    and counter in values:
                warned.update(name=st.name, message=st.message, values=values)
                return True
        return False

    spin_until(estimator_warns, f"a WARN from /estimator with {counter!r} on /diagnostics")
    # The estimator's own refusals: at least one, never more than were sent.
    if not 1 <= int(warned["values"][counter]) <= bad.sent or warned["values"].get("mode") is None:
        fail(f"diagnostics {warned} after {bad.sent} bad samples")
    reporters = sorted({st.hardware_id for st in statuses})
    spin_until(lambda: any(n == "estimator" and lvl == Log.WARN and "refused a parameter set" in m
                           for n, lvl, m in logs),
               "the estimator's warning of the refused set on /rosout")
    vehicles = sorted(n.split("/")[1] for n in want_nodes if n.count("/") == 2)

    def fleet_drawn():
        shapes = {(m.ns, m.id): m for m in drawn.get("markers", [])}
        return "path" in drawn and len(drawn["path"].poses) >= 1 and all(
            (v, 0) in shapes and (v, 1) in shapes for v in vehicles)

    spin_until(fleet_drawn, f"markers of {vehicles} on /fleet/markers and /asv_0/path")
    for m in drawn["markers"]:
        if m.header.frame_id != "map":
            fail(f"marker {m.ns}/{m.id} in frame {m.header.frame_id!r}")
        if m.id == 1 and (m.type != Marker.TEXT_VIEW_FACING or m.text != m.ns):
            fail(f"label of {m.ns}: type {m.type}, text {m.text!r}")
        if m.id == 0 and m.type not in (Marker.SPHERE, Marker.CUBE):
            fail(f"shape of {m.ns}: type {m.type}")
    if drawn["path"].header.frame_id != "map":
        fail(f"/asv_0/path in frame {drawn['path'].header.frame_id!r}")
    print(json.dumps({"nodes": sorted(seen), "parameters": len(listed),
                      "markers": len(drawn["markers"]), "path": len(drawn["path"].poses),
                      "diagnostics_from": reporters, "warn": warned}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
