//! The ROS 2 interface packages under `msgs/ros/`, compiled in so that a drifted file fails
//! `cargo test` everywhere: each package's `msg/`, `CMakeLists.txt` and `package.xml` must
//! agree, and the stand-ins for standard packages (`tf2_msgs`, `mavros_msgs`) must define
//! exactly what upstream does and what the Rust structs serialise.

use std::collections::BTreeSet;
use std::path::Path;

use crate::definitions::{GLOBAL_POSITION_TARGET, TF_MESSAGE};
use crate::geometry_msgs::TransformStamped;
use crate::mavros_msgs::GlobalPositionTarget;
use crate::schema::{assert_matches_msg, MsgDef};
use crate::tf2_msgs::TFMessage;

/// One interface package of `msgs/ros/`.
pub(crate) struct RosPackage {
    /// Package name, also its folder under `msgs/ros/`.
    pub(crate) name: &'static str,
    /// `(file name, text)` of every `.msg` in its `msg/`.
    pub(crate) msg_files: &'static [(&'static str, &'static str)],
    pub(crate) cmake_lists: &'static str,
    pub(crate) package_xml: &'static str,
    /// The packages it depends on, exactly as `package.xml` and `CMakeLists.txt` name them.
    pub(crate) dependencies: &'static [&'static str],
}

impl RosPackage {
    /// The text of `msg/<file>`.
    pub(crate) fn msg(&self, file: &str) -> &'static str {
        match self.msg_files.iter().find(|(name, _)| *name == file) {
            Some((_, text)) => text,
            None => panic!("{file} is not in the msg files of {}", self.name),
        }
    }
}

macro_rules! msg_files {
    ($package:literal: $($file:literal),+ $(,)?) => {
        &[$(($file, include_str!(concat!("../ros/", $package, "/msg/", $file)))),+]
    };
}

pub(crate) const HETPATROL_MSGS: RosPackage = RosPackage {
    name: "hetpatrol_msgs",
    msg_files: msg_files!(
        "hetpatrol_msgs": "AgentReward.msg",
        "DroneSnapshot.msg",
        "FleetMetrics.msg",
        "GoalClaim.msg",
        "LockstepTick.msg",
        "MapDatum.msg",
        "WaterSample.msg",
    ),
    cmake_lists: include_str!("../ros/hetpatrol_msgs/CMakeLists.txt"),
    package_xml: include_str!("../ros/hetpatrol_msgs/package.xml"),
    dependencies: &["builtin_interfaces", "std_msgs", "geometry_msgs"],
};

pub(crate) const TF2_MSGS: RosPackage = RosPackage {
    name: "tf2_msgs",
    msg_files: msg_files!("tf2_msgs": "TFMessage.msg"),
    cmake_lists: include_str!("../ros/tf2_msgs/CMakeLists.txt"),
    package_xml: include_str!("../ros/tf2_msgs/package.xml"),
    dependencies: &["geometry_msgs"],
};

pub(crate) const MAVROS_MSGS: RosPackage = RosPackage {
    name: "mavros_msgs",
    msg_files: msg_files!("mavros_msgs": "GlobalPositionTarget.msg"),
    cmake_lists: include_str!("../ros/mavros_msgs/CMakeLists.txt"),
    package_xml: include_str!("../ros/mavros_msgs/package.xml"),
    dependencies: &["std_msgs", "geometry_msgs"],
};

const PACKAGES: [&RosPackage; 3] = [&HETPATROL_MSGS, &TF2_MSGS, &MAVROS_MSGS];

fn ros_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("ros")
}

fn names_in(dir: &Path, keep: impl Fn(&std::fs::DirEntry) -> bool) -> BTreeSet<String> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) => panic!("{}: {e}", dir.display()),
    };
    entries
        .filter_map(|e| e.ok())
        .filter(|e| keep(e))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn every_package_on_disk_is_compiled_in() {
    let on_disk = names_in(&ros_dir(), |e| e.path().is_dir());
    let known: BTreeSet<String> = PACKAGES.iter().map(|p| p.name.to_owned()).collect();
    assert_eq!(on_disk, known, "msgs/ros/ and PACKAGES differ");
}

#[test]
fn every_msg_file_on_disk_is_compiled_in_and_built_by_cmake() {
    for package in PACKAGES {
        let name = package.name;
        let on_disk = names_in(&ros_dir().join(name).join("msg"), |e| {
            e.file_name().to_string_lossy().ends_with(".msg")
        });
        let compiled: BTreeSet<String> = package
            .msg_files
            .iter()
            .map(|(n, _)| (*n).to_owned())
            .collect();
        assert_eq!(on_disk, compiled, "{name}: msg/ and msg_files differ");

        let cmake = package.cmake_lists;
        let block = match cmake
            .split_once("rosidl_generate_interfaces(")
            .and_then(|(_, rest)| rest.split_once(')'))
        {
            Some((block, _)) => block,
            None => panic!("{name}: no rosidl_generate_interfaces(...) in CMakeLists.txt"),
        };
        let (files, deps) = match block.split_once("DEPENDENCIES") {
            Some(split) => split,
            None => panic!("{name}: rosidl_generate_interfaces has no DEPENDENCIES"),
        };
        let listed: BTreeSet<String> = files
            .split_whitespace()
            .filter_map(|t| t.trim_matches('"').strip_prefix("msg/"))
            .map(str::to_owned)
            .collect();
        assert_eq!(listed, compiled, "{name}: CMakeLists.txt and msg/ differ");
        let deps: Vec<&str> = deps.split_whitespace().collect();
        assert_eq!(deps, package.dependencies, "{name}: DEPENDENCIES");
        for dep in package.dependencies {
            assert!(
                cmake.contains(&format!("find_package({dep} REQUIRED)")),
                "{name}: no find_package({dep})"
            );
        }
        assert!(cmake.contains(&format!("project({name})")), "{name}");
        assert!(cmake.contains("find_package(rosidl_default_generators REQUIRED)"));
        assert!(cmake.contains("ament_package()"), "{name}");
    }
}

/// Every `<tag>text</tag>` of a flat XML file, in order (comments and attributes ignored).
fn xml_elements(xml: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(open) = rest.find('<') {
        rest = &rest[open + 1..];
        let Some(close) = rest.find('>') else { break };
        let tag = &rest[..close];
        rest = &rest[close + 1..];
        if tag.starts_with(['?', '!', '/']) || tag.ends_with('/') {
            continue;
        }
        let name = tag.split_whitespace().next().unwrap_or_default();
        let end = format!("</{name}>");
        if let Some(text_end) = rest.find(&end) {
            let text = &rest[..text_end];
            if !text.contains('<') {
                out.push((
                    name.to_owned(),
                    text.split_whitespace().collect::<Vec<_>>().join(" "),
                ));
            }
        }
    }
    out
}

#[test]
fn package_xml_declares_an_interface_package() {
    for package in PACKAGES {
        let name = package.name;
        let xml = package.package_xml;
        assert!(
            xml.contains(r#"<package format="3">"#),
            "{name}: not package format 3"
        );
        let elements = xml_elements(xml);
        let all = |tag: &str| -> Vec<&str> {
            elements
                .iter()
                .filter(|(t, _)| t == tag)
                .map(|(_, v)| v.as_str())
                .collect()
        };
        assert_eq!(all("name"), [name]);
        assert_eq!(
            all("version"),
            [env!("CARGO_PKG_VERSION")],
            "{name}: package.xml and Cargo version differ"
        );
        assert_eq!(
            all("buildtool_depend"),
            ["ament_cmake", "rosidl_default_generators"],
            "{name}"
        );
        assert_eq!(all("exec_depend"), ["rosidl_default_runtime"], "{name}");
        assert_eq!(
            all("member_of_group"),
            ["rosidl_interface_packages"],
            "{name}"
        );
        assert_eq!(all("build_type"), ["ament_cmake"], "{name}");
        assert_eq!(all("license"), ["MIT", "Apache-2.0"], "{name}");
        assert_eq!(all("maintainer").len(), 1, "{name}");
        assert!(!all("description").is_empty(), "{name}");

        let depends = all("depend");
        assert_eq!(depends, package.dependencies, "{name}: <depend>");
        // Every package a .msg file names must be a declared dependency.
        for (file, text) in package.msg_files {
            let def = match MsgDef::parse(text) {
                Ok(def) => def,
                Err(e) => panic!("{name}/{file}: {e}"),
            };
            for field in def.fields {
                if let Some((used, _)) = field.ty.split_once('/') {
                    assert!(
                        depends.contains(&used),
                        "{name}/{file} uses {used}, not a <depend>"
                    );
                }
            }
        }
    }
}

fn parse(what: &str, text: &str) -> MsgDef {
    match MsgDef::parse(text) {
        Ok(def) => def,
        Err(e) => panic!("{what}: {e}"),
    }
}

#[test]
fn standard_stand_ins_define_what_upstream_does() {
    for (package, file, upstream) in [
        (&TF2_MSGS, "TFMessage.msg", TF_MESSAGE),
        (
            &MAVROS_MSGS,
            "GlobalPositionTarget.msg",
            GLOBAL_POSITION_TARGET,
        ),
    ] {
        let ours = parse(file, package.msg(file));
        assert_eq!(
            ours,
            parse("upstream", upstream),
            "{}/{file} differs from upstream",
            package.name
        );
    }
}

#[test]
fn standard_stand_ins_match_the_rust_structs() {
    let tf = TFMessage {
        transforms: vec![TransformStamped::default()],
    };
    assert_matches_msg(&tf, TF2_MSGS.msg("TFMessage.msg"));
    assert_matches_msg(
        &GlobalPositionTarget::default(),
        MAVROS_MSGS.msg("GlobalPositionTarget.msg"),
    );
}
