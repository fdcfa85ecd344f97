//! The shipped rviz2 config (`rviz/hetpatrol.rviz`) against the topic table: every display
//! that subscribes names a topic the default fleet publishes, with a display class for its
//! type, and asks for no stricter QoS than the topic's publisher offers (a stricter
//! subscription never matches, REP-2003). Nothing here runs rviz2; the test reads the file as
//! rviz2 does, YAML.
// A failed unwrap is the test's failure report.
#![allow(clippy::unwrap_used)]

use hetpatrol_msgs::topics::{self, Durability, Reliability, TopicSpec};
use hetpatrol_params::ParamsFile;
use serde_yaml::Value;

/// The message type an rviz2 display class subscribes to.
fn display_type(class: &str) -> Option<&'static str> {
    Some(match class {
        "rviz_default_plugins/Map" => "nav_msgs/msg/OccupancyGrid",
        "rviz_default_plugins/MarkerArray" => "visualization_msgs/msg/MarkerArray",
        "rviz_default_plugins/Marker" => "visualization_msgs/msg/Marker",
        "rviz_default_plugins/Path" => "nav_msgs/msg/Path",
        "rviz_default_plugins/Pose" => "geometry_msgs/msg/PoseStamped",
        "rviz_default_plugins/NavSatFix" => "sensor_msgs/msg/NavSatFix",
        "rviz_default_plugins/Image" => "sensor_msgs/msg/Image",
        _ => return None,
    })
}

/// The topic of the default fleet that `name` is, if any.
fn find(name: &str, agents: &[String]) -> Option<TopicSpec> {
    topics::ALL.iter().copied().find(|t| {
        t.scope.instances(agents).iter().any(|a| match a {
            None => t.name == name,
            Some(a) => format!("/{a}/{}", t.name) == name,
        })
    })
}

#[test]
fn every_rviz_display_names_a_published_topic_of_its_type_and_qos() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/rviz/hetpatrol.rviz"))
        .unwrap();
    let doc: Value = serde_yaml::from_str(&text).unwrap();
    let manager = &doc["Visualization Manager"];
    assert_eq!(manager["Global Options"]["Fixed Frame"], "map");
    let world: hetpatrol_world::WorldParams = ParamsFile::shipped()
        .unwrap()
        .node("world_sim", "/")
        .unwrap();
    let agents: Vec<String> = world
        .roster()
        .unwrap()
        .agents()
        .map(|a| a.to_string())
        .collect();
    let displays = manager["Displays"].as_sequence().unwrap();
    let mut subscribed = Vec::new();
    for d in displays {
        let class = d["Class"].as_str().unwrap();
        let Some(topic) = d.get("Topic") else {
            continue;
        };
        let name = topic["Value"].as_str().unwrap();
        let spec = find(name, &agents).unwrap_or_else(|| panic!("{class}: no topic {name}"));
        assert_eq!(
            display_type(class),
            Some(spec.ros_type().as_str()),
            "{class} on {name}"
        );
        // Not stricter than the publisher: transient local and reliable only where offered.
        if topic["Durability Policy"] == "Transient Local" {
            assert_eq!(spec.qos.durability(), Durability::TransientLocal, "{name}");
        }
        if topic["Reliability Policy"] == "Reliable" {
            assert_eq!(spec.qos.reliability(), Reliability::Reliable, "{name}");
        }
        subscribed.push(name.to_owned());
    }
    // The view shows the lake, the estimate, the markers and every default vehicle's path.
    for want in ["/map", "/importance_estimate/grid", "/fleet/markers"] {
        assert!(subscribed.iter().any(|s| s == want), "no display of {want}");
    }
    for a in &agents {
        let path = format!("/{a}/path");
        assert!(subscribed.contains(&path), "no display of {path}");
    }
}
