/*!
A node's parameters as ROS 2 sees them: what `ros2 param list/get/describe/set` and rqt ask
the parameter services ([`crate::services`]) about.

The table is made from the node's own typed params struct, the one it was started with, so
what a tool reads is what the node runs on. Nested maps become dotted names
(`ground_truth.dynamic`), as in a params file. `use_sim_time` and `lockstep` are listed beside
them.

A node names the parameters it can apply while running ("live"). Setting one is checked as
the params file would be (the whole struct deserialised and range-checked), then handed to the
node; setting any other is refused with the reason, and the node goes on unchanged. Setting an
integer parameter to a double, or a double to an integer, is a type error as in rclcpp, except
that a whole number may be given for a double (`ros2 param set … 2` parses `2` as an integer).
*/
use std::collections::BTreeMap;

use ros2_client::parameters::{ParameterType, ParameterValue};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_yaml::{Mapping, Value};

/// Checks a candidate params tree: `Ok` when it deserialises and validates as the node's
/// struct.
type Check = Box<dyn Fn(&Value) -> Result<(), String>>;

/// One parameter of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Its value now.
    pub value: ParameterValue,
    /// Whether the node applies a change while running.
    pub live: bool,
}

/// Every parameter of one node.
pub struct ParameterTable {
    entries: BTreeMap<String, Entry>,
    /// The node's own params as a tree, the source of truth a set is checked against.
    tree: Value,
    check: Check,
}

impl std::fmt::Debug for ParameterTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParameterTable")
            .field("entries", &self.entries)
            .finish_non_exhaustive()
    }
}

/// The params of a node that has none of its own (it still lists `use_sim_time` and
/// `lockstep`).
#[derive(Serialize, serde::Deserialize, Clone, Copy, Debug, Default)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}

impl hetpatrol_params::Validate for NoParams {
    fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
        Ok(())
    }
}

/// What a set request did to one parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum SetOutcome {
    /// Applied: the node's params tree after the change.
    Applied(Value),
    /// Refused, with the reason a tool shows.
    Refused(String),
}

impl ParameterTable {
    /// The table of `params` (the node's struct as it runs), with `flags` (`use_sim_time`,
    /// `lockstep`) beside it, and the names in `live` settable at run time.
    ///
    /// # Panics
    /// Never for a params struct: they serialise to maps (a test of each node checks).
    pub fn new<T>(params: &T, flags: &[(&str, bool)], live: &[&str]) -> ParameterTable
    where
        T: Serialize + DeserializeOwned + hetpatrol_params::Validate + Default,
    {
        let tree = serde_yaml::to_value(params).unwrap_or(Value::Mapping(Mapping::new()));
        let defaults = serde_yaml::to_value(T::default()).unwrap_or(Value::Null);
        let mut entries = BTreeMap::new();
        flatten("", &tree, &defaults, &mut |name, value| {
            entries.insert(
                name.to_owned(),
                Entry {
                    value,
                    live: live.contains(&name),
                },
            );
        });
        for (name, on) in flags {
            entries.insert(
                (*name).to_owned(),
                Entry {
                    value: ParameterValue::Boolean(*on),
                    live: false,
                },
            );
        }
        let check: Check = Box::new(|v: &Value| {
            let p: T = serde_yaml::from_value(v.clone()).map_err(|e| e.to_string())?;
            p.validate().map_err(|e| e.to_string())
        });
        ParameterTable {
            entries,
            tree,
            check,
        }
    }

    /// Every name, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.keys().map(String::as_str)
    }

    /// One parameter.
    pub fn get(&self, name: &str) -> Option<&Entry> {
        self.entries.get(name)
    }

    /// `ListParameters` as rclcpp answers it: with no prefixes, the names with fewer than
    /// `depth` dots (`0`: every name); with prefixes, the names equal to one or under it
    /// within `depth` further levels. Also the distinct namespaces of the names listed.
    pub fn list(&self, prefixes: &[String], depth: u64) -> (Vec<String>, Vec<String>) {
        let within = |rest: &str| depth == 0 || (rest.matches('.').count() as u64) < depth;
        let mut names = Vec::new();
        let mut spaces: Vec<String> = Vec::new();
        for name in self.entries.keys() {
            let hit = if prefixes.is_empty() {
                within(name)
            } else {
                prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|r| r.strip_prefix('.'))
                            .is_some_and(within)
                })
            };
            if hit {
                names.push(name.clone());
                if let Some((space, _)) = name.rsplit_once('.') {
                    if !spaces.iter().any(|s| s == space) {
                        spaces.push(space.to_owned());
                    }
                }
            }
        }
        (names, spaces)
    }

    /// Whether `name` may be set now to `value`, and the params tree it gives; nothing
    /// changes until [`ParameterTable::commit`].
    pub fn try_set(&self, name: &str, value: &ParameterValue) -> SetOutcome {
        self.try_set_on(&self.tree, name, value)
    }

    fn try_set_on(&self, tree: &Value, name: &str, value: &ParameterValue) -> SetOutcome {
        let Some(entry) = self.entries.get(name) else {
            return SetOutcome::Refused(format!("parameter {name:?} is not declared by this node"));
        };
        if !entry.live {
            return SetOutcome::Refused(format!(
                "parameter {name:?} is read-only while the node runs: give it in the params file or as `-p {name}:=…` at start"
            ));
        }
        let value = match coerce(&entry.value, value) {
            Ok(v) => v,
            Err(why) => return SetOutcome::Refused(format!("parameter {name:?}: {why}")),
        };
        let mut tree = tree.clone();
        set_dotted(&mut tree, name, to_yaml(&value));
        match (self.check)(&tree) {
            Ok(()) => SetOutcome::Applied(tree),
            Err(why) => SetOutcome::Refused(format!("parameter {name:?}: {why}")),
        }
    }

    /// Every change of `changes` checked on top of the ones before it, all or nothing; the
    /// tree after all of them, or the first refusal.
    pub fn try_set_all(&self, changes: &[(String, ParameterValue)]) -> SetOutcome {
        let mut tree = self.tree.clone();
        for (name, value) in changes {
            match self.try_set_on(&tree, name, value) {
                SetOutcome::Applied(t) => tree = t,
                refused => return refused,
            }
        }
        SetOutcome::Applied(tree)
    }

    /// Makes an applied tree the table's.
    pub fn commit(&mut self, tree: Value) {
        let defaults = self.tree.clone();
        let mut fresh = BTreeMap::new();
        flatten("", &tree, &defaults, &mut |name, value| {
            fresh.insert(name.to_owned(), value);
        });
        for (name, value) in fresh {
            if let Some(e) = self.entries.get_mut(&name) {
                e.value = value;
            }
        }
        self.tree = tree;
    }
}

/// The ROS type code of a value.
pub fn type_code(v: &ParameterValue) -> u8 {
    ParameterValue::to_parameter_type_raw(v)
}

/// `value` as `current`'s type, or why it cannot be.
fn coerce(current: &ParameterValue, value: &ParameterValue) -> Result<ParameterValue, String> {
    let (want, got) = (current.to_parameter_type(), value.to_parameter_type());
    match (want, value) {
        _ if want == got => Ok(value.clone()),
        (ParameterType::Double, ParameterValue::Integer(i)) => {
            Ok(ParameterValue::Double(*i as f64))
        }
        (ParameterType::DoubleArray, ParameterValue::IntegerArray(a)) => Ok(
            ParameterValue::DoubleArray(a.iter().map(|&i| i as f64).collect()),
        ),
        _ => Err(format!("it is of type {want:?}, not {got:?}")),
    }
}

/// Calls `f` with every leaf of `tree` as a dotted name and a ROS value; `defaults` types
/// the empty arrays (a ROS array has one element type).
fn flatten(prefix: &str, tree: &Value, defaults: &Value, f: &mut dyn FnMut(&str, ParameterValue)) {
    match tree {
        Value::Mapping(m) => {
            for (k, v) in m {
                let Some(k) = k.as_str() else { continue };
                let name = if prefix.is_empty() {
                    k.to_owned()
                } else {
                    format!("{prefix}.{k}")
                };
                let d = defaults.get(k).unwrap_or(&Value::Null);
                flatten(&name, v, d, f);
            }
        }
        Value::Tagged(t) => flatten(prefix, &t.value, defaults, f),
        leaf => f(prefix, to_parameter(leaf, defaults)),
    }
}

/// A YAML leaf as a ROS value. A list of mixed or nested values, which a ROS parameter
/// cannot hold, is given as its YAML text.
fn to_parameter(v: &Value, default: &Value) -> ParameterValue {
    match v {
        Value::Null => ParameterValue::NotSet,
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => ParameterValue::Integer(i),
            None => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            if items.is_empty() {
                return empty_like(&to_parameter(default, &Value::Null))
                    .unwrap_or(ParameterValue::StringArray(Vec::new()));
            }
            if let Some(b) = items.iter().map(Value::as_bool).collect::<Option<Vec<_>>>() {
                ParameterValue::BooleanArray(b)
            } else if let Some(i) = items.iter().map(Value::as_i64).collect::<Option<Vec<_>>>() {
                ParameterValue::IntegerArray(i)
            } else if let Some(d) = items.iter().map(Value::as_f64).collect::<Option<Vec<_>>>() {
                ParameterValue::DoubleArray(d)
            } else if let Some(s) = items
                .iter()
                .map(|i| i.as_str().map(str::to_owned))
                .collect::<Option<Vec<_>>>()
            {
                ParameterValue::StringArray(s)
            } else {
                ParameterValue::String(yaml_text(v))
            }
        }
        other => ParameterValue::String(yaml_text(other)),
    }
}

/// An empty array of the same type as `p`.
fn empty_like(p: &ParameterValue) -> Option<ParameterValue> {
    Some(match p {
        ParameterValue::BooleanArray(_) => ParameterValue::BooleanArray(Vec::new()),
        ParameterValue::IntegerArray(_) => ParameterValue::IntegerArray(Vec::new()),
        ParameterValue::DoubleArray(_) => ParameterValue::DoubleArray(Vec::new()),
        ParameterValue::StringArray(_) => ParameterValue::StringArray(Vec::new()),
        _ => return None,
    })
}

fn yaml_text(v: &Value) -> String {
    serde_yaml::to_string(v)
        .map(|s| s.trim_end().to_owned())
        .unwrap_or_default()
}

/// A ROS value as YAML.
fn to_yaml(v: &ParameterValue) -> Value {
    match v {
        ParameterValue::NotSet => Value::Null,
        ParameterValue::Boolean(b) => Value::Bool(*b),
        ParameterValue::Integer(i) => Value::from(*i),
        ParameterValue::Double(d) => Value::from(*d),
        ParameterValue::String(s) => Value::String(s.clone()),
        ParameterValue::ByteArray(a) => {
            Value::Sequence(a.iter().map(|&b| Value::from(b)).collect())
        }
        ParameterValue::BooleanArray(a) => {
            Value::Sequence(a.iter().map(|&b| Value::Bool(b)).collect())
        }
        ParameterValue::IntegerArray(a) => {
            Value::Sequence(a.iter().map(|&i| Value::from(i)).collect())
        }
        ParameterValue::DoubleArray(a) => {
            Value::Sequence(a.iter().map(|&d| Value::from(d)).collect())
        }
        ParameterValue::StringArray(a) => {
            Value::Sequence(a.iter().map(|s| Value::String(s.clone())).collect())
        }
    }
}

fn set_dotted(tree: &mut Value, name: &str, value: Value) {
    let mut at = tree;
    let parts: Vec<&str> = name.split('.').collect();
    for part in &parts[..parts.len() - 1] {
        let key = Value::String((*part).to_owned());
        let Value::Mapping(m) = at else { return };
        at = m
            .entry(key)
            .or_insert_with(|| Value::Mapping(Mapping::new()));
    }
    if let Value::Mapping(m) = at {
        m.insert(Value::String(parts[parts.len() - 1].to_owned()), value);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, serde::Deserialize, Clone, Debug, PartialEq, Default)]
    #[serde(default, deny_unknown_fields)]
    struct Inner {
        dynamic: bool,
    }

    #[derive(Serialize, serde::Deserialize, Clone, Debug, PartialEq)]
    #[serde(default, deny_unknown_fields)]
    struct P {
        period_s: f64,
        mode: String,
        samples: i64,
        starts: Vec<i64>,
        names: Vec<String>,
        truth: Inner,
    }

    impl Default for P {
        fn default() -> Self {
            P {
                period_s: 1.0,
                mode: "miopic".to_owned(),
                samples: 10,
                starts: vec![1, 2],
                names: Vec::new(),
                truth: Inner { dynamic: false },
            }
        }
    }

    impl hetpatrol_params::Validate for P {
        fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
            if self.period_s > 0.0 {
                Ok(())
            } else {
                Err(hetpatrol_params::Invalid::new(
                    "period_s",
                    self.period_s,
                    "must be > 0",
                ))
            }
        }
    }

    fn table() -> ParameterTable {
        let p = P {
            starts: Vec::new(),
            ..P::default()
        };
        ParameterTable::new(&p, &[("use_sim_time", true)], &["period_s"])
    }

    #[test]
    fn flattens_the_struct_with_ros_types() {
        let t = table();
        let names: Vec<&str> = t.names().collect();
        assert_eq!(
            names,
            [
                "mode",
                "names",
                "period_s",
                "samples",
                "starts",
                "truth.dynamic",
                "use_sim_time"
            ]
        );
        let v = |n: &str| t.get(n).unwrap().value.clone();
        assert_eq!(v("period_s"), ParameterValue::Double(1.0));
        assert_eq!(v("samples"), ParameterValue::Integer(10));
        assert_eq!(v("mode"), ParameterValue::String("miopic".into()));
        assert_eq!(v("truth.dynamic"), ParameterValue::Boolean(false));
        assert_eq!(v("use_sim_time"), ParameterValue::Boolean(true));
        // An empty list takes its type from the default's elements.
        assert_eq!(v("starts"), ParameterValue::IntegerArray(vec![]));
        assert_eq!(v("names"), ParameterValue::StringArray(vec![]));
        assert!(t.get("period_s").unwrap().live);
        assert!(!t.get("mode").unwrap().live);
    }

    #[test]
    fn lists_by_prefix_and_depth_as_rclcpp() {
        let t = table();
        let (names, spaces) = t.list(&[], 1);
        assert!(!names.contains(&"truth.dynamic".to_owned()));
        assert!(spaces.is_empty());
        let (names, spaces) = t.list(&["truth".to_owned()], 0);
        assert_eq!(names, ["truth.dynamic"]);
        assert_eq!(spaces, ["truth"]);
        assert_eq!(t.list(&[], 0).0.len(), 7);
    }

    #[test]
    fn sets_a_live_parameter_checked_as_the_file_is() {
        let mut t = table();
        let SetOutcome::Applied(tree) = t.try_set("period_s", &ParameterValue::Double(0.25)) else {
            panic!("refused")
        };
        let p: P = serde_yaml::from_value(tree.clone()).unwrap();
        assert_eq!(p.period_s, 0.25);
        t.commit(tree);
        assert_eq!(
            t.get("period_s").unwrap().value,
            ParameterValue::Double(0.25)
        );
        // A whole number for a double, as `ros2 param set` sends `2`.
        assert!(matches!(
            t.try_set("period_s", &ParameterValue::Integer(2)),
            SetOutcome::Applied(_)
        ));
    }

    #[test]
    fn refuses_unknown_read_only_mistyped_and_out_of_range_sets() {
        let t = table();
        let refused = |n: &str, v: ParameterValue| match t.try_set(n, &v) {
            SetOutcome::Refused(why) => why,
            SetOutcome::Applied(_) => panic!("{n} accepted"),
        };
        assert!(refused("nope", ParameterValue::Integer(1)).contains("not declared"));
        assert!(refused("mode", ParameterValue::String("none".into())).contains("read-only"));
        assert!(refused("period_s", ParameterValue::String("fast".into())).contains("type"));
        assert!(refused("period_s", ParameterValue::Double(-1.0)).contains("must be > 0"));
        // All or nothing: a good change before a bad one is not applied either.
        let both = [
            ("period_s".to_owned(), ParameterValue::Double(3.0)),
            ("mode".to_owned(), ParameterValue::String("none".into())),
        ];
        assert!(matches!(t.try_set_all(&both), SetOutcome::Refused(_)));
        assert_eq!(
            t.get("period_s").unwrap().value,
            ParameterValue::Double(1.0)
        );
    }
}
