//! ROS 2 params files, read the same way by headless runs and live nodes.
//!
//! # Brief overview
//!
//! A params file is the YAML that `ros2 run … --ros-args --params-file FILE` takes:
//!
//! ```yaml
//! /**:                      # every node
//!   ros__parameters:
//!     influence_radius: 2.0
//! world_sim:                # one node, by name (or /ns/name, or /**/name)
//!   ros__parameters:
//!     ground_truth:
//!       dynamic: false      # nested maps are the dotted name ground_truth.dynamic
//! ```
//!
//! [`ParamsFile`] holds such a document plus `-p name:=value` overrides, and
//! [`ParamsFile::node`] turns the parameters that apply to one node into that node's typed
//! params struct. A name the node does not declare is an error naming the parameter
//! ([`Error::Unknown`]); in the `/**` section, names are broadcast, so a node takes only those
//! it declares and [`ParamsFile::check_wildcards`] reports names no node declares.
//! Range checks live with each struct, via [`Validate`], and report [`Invalid`].
//!
//! ```
//! use hetpatrol_params::ParamsFile;
//! #[derive(serde::Serialize, serde::Deserialize, Default, Debug)]
//! #[serde(default, deny_unknown_fields)]
//! struct Asv { lookahead: u32 }
//! impl hetpatrol_params::Validate for Asv {
//!     fn validate(&self) -> Result<(), hetpatrol_params::Invalid> { Ok(()) }
//! }
//! let file = ParamsFile::parse("asv:\n  ros__parameters:\n    lookahead: 4\n", "inline")?;
//! let p: Asv = file.node("asv", "/asv_0")?;
//! assert_eq!(p.lookahead, 4);
//! # Ok::<(), hetpatrol_params::Error>(())
//! ```
#![warn(missing_docs)]

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_yaml::{Mapping, Value};

/// The key under a node that holds its parameters.
const ROS_PARAMETERS: &str = "ros__parameters";

/// Parameters every node takes that are not part of any node's own struct: ROS 2's
/// `use_sim_time`, and `lockstep`, the simulation's deterministic mode (with sim time only).
const ROS_GLOBAL: &[&str] = &["use_sim_time", "lockstep"];

/// The shipped fleet params file (`params/fleet_default.yaml`), compiled in: what every
/// command and node reads when no params file is given.
pub const SHIPPED: &str = include_str!("../../../params/fleet_default.yaml");

/// The name [`SHIPPED`] goes by in messages.
pub const SHIPPED_NAME: &str = "params/fleet_default.yaml";

/// Errors of loading params files and building params structs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The file could not be read.
    #[error("reading params file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The document is not YAML, or not in params-file form.
    #[error("{source_name}: {reason}")]
    Syntax {
        /// File name or other label of the document.
        source_name: String,
        /// What is wrong, with line and column where YAML knows them.
        reason: String,
    },
    /// A parameter the node does not declare.
    #[error("{source_name}: unknown parameter `{name}` for node `{node}`{hint}")]
    Unknown {
        /// Label of the document.
        source_name: String,
        /// The node.
        node: String,
        /// Dotted parameter name.
        name: String,
        /// ", expected one of …" when known.
        hint: String,
    },
    /// A parameter whose value has the wrong type.
    #[error("{source_name}: parameter `{name}` of node `{node}`: {reason}")]
    BadValue {
        /// Label of the document.
        source_name: String,
        /// The node.
        node: String,
        /// Dotted parameter name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A parameter outside its allowed range.
    #[error("node `{node}`: {invalid}")]
    Invalid {
        /// The node.
        node: String,
        /// Which parameter and why.
        invalid: Invalid,
    },
    /// A malformed `-p name:=value` override.
    #[error("bad parameter override {0:?}: expected name:=value")]
    BadOverride(String),
}

/// A parameter value outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{name}` = {value}: {why}")]
pub struct Invalid {
    /// Dotted parameter name.
    pub name: String,
    /// The offending value, printed.
    pub value: String,
    /// What is allowed.
    pub why: String,
}

impl Invalid {
    /// An error for parameter `name` holding `value`.
    pub fn new(name: &str, value: impl std::fmt::Display, why: &str) -> Invalid {
        Invalid {
            name: name.to_owned(),
            value: value.to_string(),
            why: why.to_owned(),
        }
    }
}

/// Range checks of a params struct, run by [`ParamsFile::node`] after parsing.
pub trait Validate {
    /// `Err` naming the first parameter out of range.
    fn validate(&self) -> Result<(), Invalid>;
}

/// A params file plus command-line overrides.
#[derive(Clone, Debug, Default)]
pub struct ParamsFile {
    source_name: String,
    /// Node key → its `ros__parameters` mapping.
    nodes: Vec<(String, Mapping)>,
}

impl ParamsFile {
    /// A file with no parameters: every node gets its defaults.
    pub fn empty() -> ParamsFile {
        ParamsFile {
            source_name: "defaults".to_owned(),
            nodes: Vec::new(),
        }
    }

    /// The shipped fleet params ([`SHIPPED`]).
    ///
    /// # Errors
    /// Never for the file as shipped (a test parses it).
    pub fn shipped() -> Result<ParamsFile, Error> {
        ParamsFile::parse(SHIPPED, SHIPPED_NAME)
    }

    /// `path`, or the shipped file when `None`.
    ///
    /// # Errors
    /// As [`ParamsFile::load`].
    pub fn load_or_shipped(path: Option<&Path>) -> Result<ParamsFile, Error> {
        match path {
            Some(p) => ParamsFile::load(p),
            None => ParamsFile::shipped(),
        }
    }

    /// Applies one command-line override: `node:name:=value` for one node, or
    /// `name:=value` for every node (the `/**` section). The one grammar every command and
    /// the launcher's children share.
    ///
    /// # Errors
    /// [`Error::BadOverride`] when it is neither form.
    pub fn apply_override(&mut self, o: &str) -> Result<(), Error> {
        match o.split_once(':').filter(|(_, rest)| !rest.starts_with('=')) {
            Some((node, assignment)) => self.set_override(node, assignment),
            None => self.set_override("/**", o),
        }
    }

    /// Lays `later` over this file, as a later `--params-file` is laid over an earlier one:
    /// a section both have takes `later`'s values parameter by parameter (nested maps merged
    /// key by key), and sections only `later` has are added.
    pub fn merge(&mut self, later: ParamsFile) {
        for (key, section) in later.nodes {
            match self.nodes.iter_mut().find(|(k, _)| *k == key) {
                Some((_, mine)) => {
                    for (k, v) in section {
                        merge(mine, k, v);
                    }
                }
                None => self.nodes.push((key, section)),
            }
        }
        self.source_name = format!("{} + {}", self.source_name, later.source_name);
    }

    /// Reads a params file.
    pub fn load(path: &Path) -> Result<ParamsFile, Error> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        ParamsFile::parse(&text, &path.display().to_string())
    }

    /// Parses a params document; `source_name` labels errors.
    pub fn parse(text: &str, source_name: &str) -> Result<ParamsFile, Error> {
        let syntax = |reason: String| Error::Syntax {
            source_name: source_name.to_owned(),
            reason,
        };
        let doc: Value = serde_yaml::from_str(text).map_err(|e| syntax(e.to_string()))?;
        let mut nodes = Vec::new();
        match doc {
            Value::Null => {}
            Value::Mapping(top) => {
                for (key, body) in top {
                    let key = key
                        .as_str()
                        .ok_or_else(|| syntax(format!("node key {key:?} is not a string")))?
                        .to_owned();
                    let mut body = match body {
                        Value::Mapping(m) => m,
                        _ => return Err(syntax(format!("`{key}` must map to ros__parameters"))),
                    };
                    let params = body.remove(ROS_PARAMETERS).ok_or_else(|| {
                        syntax(format!("`{key}` has no `{ROS_PARAMETERS}` section"))
                    })?;
                    if let Some((other, _)) = body.into_iter().next() {
                        return Err(syntax(format!(
                            "`{key}` has {other:?} beside `{ROS_PARAMETERS}`"
                        )));
                    }
                    let params = match params {
                        Value::Mapping(m) => m,
                        Value::Null => Mapping::new(),
                        _ => {
                            return Err(syntax(format!(
                                "`{key}.{ROS_PARAMETERS}` must be a mapping"
                            )))
                        }
                    };
                    nodes.push((key, params));
                }
            }
            _ => {
                return Err(syntax(
                    "a params file is a mapping of node names".to_owned(),
                ))
            }
        }
        Ok(ParamsFile {
            source_name: source_name.to_owned(),
            nodes,
        })
    }

    /// Applies `name:=value` for `node` (a node name, or `/**` for every node). The value is
    /// read as a YAML scalar or flow collection, as `ros2 run -p` does.
    pub fn set_override(&mut self, node: &str, assignment: &str) -> Result<(), Error> {
        let (name, value) = assignment
            .split_once(":=")
            .filter(|(n, _)| !n.is_empty())
            .ok_or_else(|| Error::BadOverride(assignment.to_owned()))?;
        let value: Value =
            serde_yaml::from_str(value).map_err(|_| Error::BadOverride(assignment.to_owned()))?;
        self.set(node, name, value);
        Ok(())
    }

    /// Sets dotted parameter `name` of `node` (a node name or `/**`) to `value`.
    pub fn set(&mut self, node: &str, name: &str, value: Value) {
        let idx = match self.nodes.iter().position(|(k, _)| k == node) {
            Some(i) => i,
            None => {
                self.nodes.push((node.to_owned(), Mapping::new()));
                self.nodes.len() - 1
            }
        };
        let mut map = &mut self.nodes[idx].1;
        let parts: Vec<&str> = name.split('.').collect();
        for part in &parts[..parts.len() - 1] {
            let key = Value::String((*part).to_owned());
            if !matches!(map.get(&key), Some(Value::Mapping(_))) {
                map.insert(key.clone(), Value::Mapping(Mapping::new()));
            }
            map = match map.get_mut(&key) {
                Some(Value::Mapping(m)) => m,
                _ => unreachable!("inserted a mapping above"),
            };
        }
        map.insert(Value::String(parts[parts.len() - 1].to_owned()), value);
    }

    /// Whether `use_sim_time` is set for the node (ROS-wide parameter).
    pub fn use_sim_time(&self, node: &str, namespace: &str) -> bool {
        self.flag(node, namespace, "use_sim_time")
    }

    /// Whether `lockstep` (the deterministic mode) is set for the node. It needs sim time:
    /// without `use_sim_time` it is off.
    pub fn lockstep(&self, node: &str, namespace: &str) -> bool {
        self.use_sim_time(node, namespace) && self.flag(node, namespace, "lockstep")
    }

    fn flag(&self, node: &str, namespace: &str, name: &str) -> bool {
        self.sections(node, namespace)
            .filter_map(|(_, m)| m.get(name))
            .filter_map(Value::as_bool)
            .last()
            .unwrap_or(false)
    }

    /// The sections that apply to `node` in `namespace`, in increasing precedence, each with
    /// whether it is a wildcard section.
    fn sections<'a>(
        &'a self,
        node: &'a str,
        namespace: &'a str,
    ) -> impl Iterator<Item = (bool, &'a Mapping)> + 'a {
        let ns = namespace.trim_end_matches('/');
        let full = format!("{ns}/{node}");
        let full = if full.starts_with('/') {
            full
        } else {
            format!("/{full}")
        };
        let rank = move |key: &str| -> Option<u8> {
            match key {
                "/**" => Some(0),
                k if k == format!("/**/{node}") => Some(1),
                k if k == node || k == format!("/{node}") => Some(2),
                k if k == full || k == full.trim_start_matches('/') => Some(3),
                _ => None,
            }
        };
        let mut ranked: Vec<(u8, &Mapping)> = self
            .nodes
            .iter()
            .filter_map(|(k, m)| rank(k).map(|r| (r, m)))
            .collect();
        ranked.sort_by_key(|(r, _)| *r);
        ranked.into_iter().map(|(r, m)| (r == 0, m))
    }

    /// Builds the typed params of `node` in `namespace` ("" or "/" for the root): defaults,
    /// then `/**`, then `/**/node`, then `node`, then `/ns/node`, merged key by key, then
    /// [`Validate::validate`].
    pub fn node<T>(&self, node: &str, namespace: &str) -> Result<T, Error>
    where
        T: Serialize + DeserializeOwned + Default + Validate,
    {
        let declared = match serde_yaml::to_value(T::default()) {
            Ok(Value::Mapping(m)) => m,
            _ => Mapping::new(),
        };
        let mut merged = Mapping::new();
        for (wildcard, section) in self.sections(node, namespace) {
            for (k, v) in section {
                let global = k.as_str().is_some_and(|k| ROS_GLOBAL.contains(&k));
                if global || (wildcard && !declared.contains_key(k)) {
                    continue;
                }
                merge(&mut merged, k.clone(), v.clone());
            }
        }
        let de = Value::Mapping(merged);
        let parsed: T = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            self.describe(node, &path, &inner)
        })?;
        parsed.validate().map_err(|invalid| Error::Invalid {
            node: node.to_owned(),
            invalid,
        })?;
        Ok(parsed)
    }

    /// Names in `/**` that none of `declared_by` (the default params of every node that
    /// reads this file) declares: almost always a typo.
    pub fn check_wildcards(&self, declared_by: &[Value]) -> Result<(), Error> {
        for (key, section) in &self.nodes {
            if key != "/**" {
                continue;
            }
            for (k, _) in section {
                let name = k.as_str().unwrap_or_default();
                let known = ROS_GLOBAL.contains(&name)
                    || declared_by
                        .iter()
                        .any(|d| d.as_mapping().is_some_and(|m| m.contains_key(k)));
                if !known {
                    return Err(Error::Unknown {
                        source_name: self.source_name.clone(),
                        node: "/**".to_owned(),
                        name: name.to_owned(),
                        hint: String::new(),
                    });
                }
            }
        }
        Ok(())
    }

    fn describe(&self, node: &str, path: &str, inner: &str) -> Error {
        let source_name = self.source_name.clone();
        if let Some(rest) = inner.strip_prefix("unknown field `") {
            let (field, hint) = rest.split_once('`').unwrap_or((rest, ""));
            // serde_path_to_error's path may or may not already end at the unknown field.
            let name = if path == "." || path.is_empty() {
                field.to_owned()
            } else if path == field || path.ends_with(&format!(".{field}")) {
                path.to_owned()
            } else {
                format!("{path}.{field}")
            };
            return Error::Unknown {
                source_name,
                node: node.to_owned(),
                name,
                hint: hint.split(" at line").next().unwrap_or("").to_owned(),
            };
        }
        Error::BadValue {
            source_name,
            node: node.to_owned(),
            name: path.to_owned(),
            reason: inner.to_owned(),
        }
    }
}

/// Deep merge: mappings merge key by key, anything else replaces.
fn merge(into: &mut Mapping, key: Value, value: Value) {
    match (into.get_mut(&key), value) {
        (Some(Value::Mapping(old)), Value::Mapping(new)) => {
            for (k, v) in new {
                merge(old, k, v);
            }
        }
        (_, value) => {
            into.insert(key, value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct Inner {
        dynamic: bool,
        peaks: u32,
    }
    impl Default for Inner {
        fn default() -> Self {
            Inner {
                dynamic: false,
                peaks: 6,
            }
        }
    }

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct World {
        radius: f64,
        seed: u64,
        truth: Inner,
    }
    impl Default for World {
        fn default() -> Self {
            World {
                radius: 2.0,
                seed: 0,
                truth: Inner::default(),
            }
        }
    }
    impl Validate for World {
        fn validate(&self) -> Result<(), Invalid> {
            if self.radius < 0.0 {
                return Err(Invalid::new("radius", self.radius, "must be >= 0"));
            }
            Ok(())
        }
    }

    #[test]
    fn a_later_file_overrides_parameter_by_parameter() {
        let mut first = ParamsFile::parse(DOC, "first").expect("valid");
        let later = ParamsFile::parse(
            "world:\n  ros__parameters:\n    truth:\n      peaks: 2\n    radius: 1.5\n\
             other:\n  ros__parameters:\n    x: 1\n",
            "later",
        )
        .expect("valid");
        first.merge(later);
        let w: World = first.node("world", "/").expect("valid");
        // truth.dynamic stays from the first file, truth.peaks and radius come from the later.
        assert_eq!(
            w,
            World {
                radius: 1.5,
                seed: 0,
                truth: Inner {
                    dynamic: true,
                    peaks: 2
                }
            }
        );
        let w: World = first.node("world", "/sim").expect("valid");
        assert_eq!(w.seed, 7);
    }

    const DOC: &str = "
/**:
  ros__parameters:
    use_sim_time: true
    radius: 3.0
    lookahead: 4
world:
  ros__parameters:
    truth:
      dynamic: true
/sim/world:
  ros__parameters:
    seed: 7
";

    #[test]
    fn merges_sections_in_precedence_order() {
        let f = ParamsFile::parse(DOC, "doc").expect("valid");
        let w: World = f.node("world", "/sim").expect("valid");
        assert_eq!(
            w,
            World {
                radius: 3.0,
                seed: 7,
                truth: Inner {
                    dynamic: true,
                    peaks: 6
                }
            }
        );
        let w: World = f.node("world", "").expect("valid");
        assert_eq!(w.seed, 0);
        assert!(f.use_sim_time("world", ""));
    }

    #[test]
    fn unknown_names_are_errors_naming_the_parameter() {
        let f = ParamsFile::parse(
            "world:\n  ros__parameters:\n    truth:\n      peak: 3\n",
            "f.yaml",
        )
        .expect("valid yaml");
        let err = f.node::<World>("world", "").expect_err("unknown");
        let msg = err.to_string();
        assert!(
            matches!(err, Error::Unknown { ref name, .. } if name == "truth.peak"),
            "{msg}"
        );
        assert!(
            msg.contains("f.yaml") && msg.contains("truth.peak"),
            "{msg}"
        );
        // Wildcard names no node declares are caught by check_wildcards.
        let f = ParamsFile::parse(DOC, "doc").expect("valid");
        let declared = serde_yaml::to_value(World::default()).expect("serialisable");
        let err = f
            .check_wildcards(std::slice::from_ref(&declared))
            .expect_err("lookahead unknown");
        assert!(err.to_string().contains("lookahead"));
        let other = serde_yaml::from_str("lookahead: 4").expect("yaml");
        f.check_wildcards(&[declared, other]).expect("all known");
    }

    #[test]
    fn bad_types_and_ranges_are_errors() {
        let f =
            ParamsFile::parse("world:\n  ros__parameters:\n    seed: many\n", "f").expect("yaml");
        let msg = f
            .node::<World>("world", "")
            .expect_err("bad type")
            .to_string();
        assert!(msg.contains("`seed`"), "{msg}");
        let mut f = ParamsFile::empty();
        f.set_override("world", "radius:=-1.5")
            .expect("well formed");
        let err = f.node::<World>("world", "").expect_err("negative");
        assert!(err.to_string().contains("radius"), "{err}");
        assert!(f.set_override("world", "radius=2").is_err());
        assert!(f.set_override("world", ":=2").is_err());
    }

    #[test]
    fn dotted_overrides_reach_nested_params() {
        let mut f = ParamsFile::parse(DOC, "doc").expect("valid");
        f.set_override("world", "truth.peaks:=2").expect("ok");
        let w: World = f.node("world", "").expect("valid");
        assert_eq!(
            w.truth,
            Inner {
                dynamic: true,
                peaks: 2
            }
        );
    }

    #[test]
    fn malformed_documents_are_errors() {
        for doc in [
            "- a\n- b\n",
            "world: 3\n",
            "world:\n  params: {}\n",
            "world:\n  ros__parameters: 3\n",
            "world: [\n",
            "world:\n  ros__parameters: {}\n  extra: 1\n",
        ] {
            assert!(ParamsFile::parse(doc, "d").is_err(), "{doc:?}");
        }
        assert!(ParamsFile::parse("", "d")
            .expect("empty is fine")
            .nodes
            .is_empty());
    }
}
