/*!
`--ros-args` parsing and name resolution, as `rcl` does it for C++ and Python nodes.

A node binary's command line is `NODE [OWN OPTIONS] [--ros-args ROS ARGS [--]]`. The ROS
arguments understood are:

| argument | meaning |
|---|---|
| `--params-file FILE` | a ROS 2 params file (node sections and the all-nodes wildcard section); repeatable, later files override earlier ones parameter by parameter |
| `-p NAME:=VALUE`, `--param NAME:=VALUE` | one parameter of this node (YAML value) |
| `-r __ns:=/NS`, `-r __node:=NAME` | namespace and node name |
| `-r FROM:=TO`, `--remap FROM:=TO` | topic remap; names may be relative to the namespace |
| `-r NODE:RULE` | any of the two above for the node named `NODE` only (its name before `__node`) |
| `--log-level LEVEL` | `debug`, `info`, `warn`, `error`, `fatal`, or a tracing filter (`hetpatrol_world=trace`…) |
| `--log-level LOGGER:=LEVEL` | the level of one logger: the node's own (`NODE` or `NS.NODE`, as rcl names it) sets the node's |

Anything else after `--ros-args` is an error naming the argument, so a typo never passes
silently; so is a log level that is neither form. Everything before `--ros-args` (and after a
closing `--`) is left to the node.
*/
use std::path::PathBuf;

use crate::Error;

/// One `-r [NODE:]FROM:=TO` rule.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NameRule {
    /// The node it is for (`None`: every node).
    pub node: Option<String>,
    /// `__ns`, `__node`, or a topic name.
    pub from: String,
    /// The replacement.
    pub to: String,
}

/// The names one node ends up with after the rules that apply to it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NodeNames {
    /// `__ns`, normalised to start with `/`.
    pub namespace: Option<String>,
    /// `__node`.
    pub node_name: Option<String>,
    /// Topic remaps `(from, to)` in order, as written.
    pub remaps: Vec<(String, String)>,
}

/// What `--ros-args` said.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `--params-file`, in order.
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value`, in order.
    pub params: Vec<String>,
    /// `-r` rules, in order.
    pub rules: Vec<NameRule>,
    /// `--log-level` values, in order.
    pub log_levels: Vec<String>,
}

/// rcl's severity names, as tracing levels.
fn rcl_level(level: &str) -> Option<&'static str> {
    match level.to_ascii_lowercase().as_str() {
        "debug" => Some("debug"),
        "info" | "unset" => Some("info"),
        "warn" => Some("warn"),
        "error" | "fatal" => Some("error"),
        _ => None,
    }
}

impl RosArgs {
    /// Splits a command line (without the program name) into the node's own arguments and the
    /// ROS arguments.
    ///
    /// # Errors
    /// [`Error::Args`] for an unknown ROS argument, a missing value or a malformed rule.
    pub fn parse<I, S>(args: I) -> Result<(Vec<String>, RosArgs), Error>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut own = Vec::new();
        let mut ros = RosArgs::default();
        let mut it = args.into_iter().map(Into::into);
        let mut in_ros = false;
        let bad = |msg: String| Error::Args(msg);
        while let Some(a) = it.next() {
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    own.push(a);
                }
                continue;
            }
            let mut value = |flag: &str| {
                it.next()
                    .ok_or_else(|| bad(format!("`{flag}` needs a value")))
            };
            match a.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "--params-file" => ros.params_files.push(PathBuf::from(value(&a)?)),
                "-p" | "--param" => {
                    let v = value(&a)?;
                    if !v.contains(":=") {
                        return Err(bad(format!("parameter {v:?} is not NAME:=VALUE")));
                    }
                    ros.params.push(v);
                }
                "-r" | "--remap" => ros.rules.push(parse_rule(&value(&a)?)?),
                "--log-level" => {
                    let v = value(&a)?;
                    check_log_level(&v)?;
                    ros.log_levels.push(v);
                }
                other => return Err(bad(format!("unknown ROS argument `{other}`"))),
            }
        }
        Ok((own, ros))
    }

    /// The namespace, name and remaps of the node named `node` (before any `__node` rule):
    /// the rules for every node and those scoped to it, in order; a later `__ns` or `__node`
    /// wins, as in rcl.
    pub fn names_for(&self, node: &str) -> NodeNames {
        let mut names = NodeNames::default();
        for r in self
            .rules
            .iter()
            .filter(|r| r.node.as_deref().is_none_or(|n| n == node))
        {
            match r.from.as_str() {
                // Checked when parsed.
                "__ns" => names.namespace = normalise_namespace(&r.to).ok(),
                "__node" | "__name" => names.node_name = Some(r.to.clone()),
                _ => names.remaps.push((r.from.clone(), r.to.clone())),
            }
        }
        names
    }

    /// The tracing filter for the node `node` in `namespace`, and a note for every
    /// `LOGGER:=LEVEL` naming a logger this node does not have (logged once logging is up,
    /// so nothing is dropped unsaid).
    pub fn log_filter(&self, node: &str, namespace: &str) -> (String, Vec<String>) {
        let own_logger = crate::rosout::logger_name(namespace, node);
        let mut default = "info";
        let mut directives = Vec::new();
        let mut notes = Vec::new();
        for v in &self.log_levels {
            if let Some((logger, level)) = v.split_once(":=") {
                let Some(level) = rcl_level(level) else {
                    continue;
                };
                if logger == node || logger == own_logger {
                    default = level;
                } else {
                    notes.push(format!(
                        "--log-level {v}: this node's logger is {own_logger}; no logger named                          {logger:?} here"
                    ));
                }
            } else if let Some(level) = rcl_level(v) {
                default = level;
            } else {
                directives.push(v.clone());
            }
        }
        let mut filter = vec![default.to_owned()];
        filter.extend(directives);
        (filter.join(","), notes)
    }
}

/// `[NODE:]FROM:=TO`.
fn parse_rule(v: &str) -> Result<NameRule, Error> {
    let malformed = || Error::Args(format!("remap rule {v:?} is not [NODE:]FROM:=TO"));
    let (lhs, to) = v
        .split_once(":=")
        .filter(|(f, t)| !f.is_empty() && !t.is_empty())
        .ok_or_else(malformed)?;
    let (node, from) = match lhs.split_once(':') {
        Some((n, f)) if !f.is_empty() => {
            check_token(n)?;
            (Some(n.to_owned()), f)
        }
        Some(_) => return Err(malformed()),
        None => (None, lhs),
    };
    match from {
        "__ns" => {
            normalise_namespace(to)?;
        }
        "__node" | "__name" => check_token(to)?,
        _ => {}
    }
    Ok(NameRule {
        node,
        from: from.to_owned(),
        to: to.to_owned(),
    })
}

/// An rcl level, `LOGGER:=LEVEL`, or a tracing filter.
fn check_log_level(v: &str) -> Result<(), Error> {
    let ok = match v.split_once(":=") {
        Some((logger, level)) => !logger.is_empty() && rcl_level(level).is_some(),
        // A bare word would be a tracing target at every level: a misspelt level must not
        // pass as one, so each directive is a level or `target=level`.
        None => {
            rcl_level(v).is_some()
                || (v.split(',').all(|d| {
                    d.contains('=')
                        || matches!(d, "trace" | "debug" | "info" | "warn" | "error" | "off")
                }) && tracing_subscriber::EnvFilter::try_new(v).is_ok())
        }
    };
    if ok {
        Ok(())
    } else {
        Err(Error::Args(format!(
            "log level {v:?} is not debug|info|warn|error|fatal, LOGGER:=LEVEL or a tracing filter"
        )))
    }
}

/// `ns` as an absolute namespace without a trailing `/` (the root is `/`).
///
/// # Errors
/// [`Error::Args`] when a token is not a ROS name token.
pub fn normalise_namespace(ns: &str) -> Result<String, Error> {
    let body = ns.trim_matches('/');
    if body.is_empty() {
        return Ok("/".to_owned());
    }
    for token in body.split('/') {
        check_token(token)?;
    }
    Ok(format!("/{body}"))
}

fn check_token(token: &str) -> Result<(), Error> {
    let mut c = token.chars();
    let ok = matches!(c.next(), Some(f) if f.is_ascii_alphabetic() || f == '_')
        && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !token.contains("__");
    if ok {
        Ok(())
    } else {
        Err(Error::Args(format!("{token:?} is not a ROS name token")))
    }
}

/// Expands `name` in `namespace`: absolute names stay, relative ones get the namespace
/// prefix, `~/x` becomes `NAMESPACE/NODE/x`.
pub fn expand(name: &str, namespace: &str, node: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    if name.starts_with('/') {
        name.to_owned()
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else {
        format!("{ns}/{name}")
    }
}

/// The fully qualified topic name of `name` after expansion and the first matching remap rule
/// (rules are matched on expanded names, as rcl does).
pub fn resolve(name: &str, namespace: &str, node: &str, remaps: &[(String, String)]) -> String {
    let full = expand(name, namespace, node);
    for (from, to) in remaps {
        if expand(from, namespace, node) == full {
            return expand(to, namespace, node);
        }
    }
    full
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn splits_own_and_ros_arguments() {
        let (own, ros) = RosArgs::parse([
            "--duration",
            "5",
            "--ros-args",
            "--params-file",
            "p.yaml",
            "-p",
            "seed:=3",
            "-r",
            "__ns:=asv_1/",
            "-r",
            "__node:=planner",
            "-r",
            "command:=/other/command",
            "--log-level",
            "debug",
            "--params-file",
            "q.yaml",
            "--",
            "--verbose",
        ])
        .expect("valid");
        assert_eq!(own, vec!["--duration", "5", "--verbose"]);
        assert_eq!(
            ros.params_files,
            vec![PathBuf::from("p.yaml"), PathBuf::from("q.yaml")]
        );
        assert_eq!(ros.params, vec!["seed:=3"]);
        let names = ros.names_for("asv");
        assert_eq!(names.namespace.as_deref(), Some("/asv_1"));
        assert_eq!(names.node_name.as_deref(), Some("planner"));
        assert_eq!(
            names.remaps,
            vec![("command".to_owned(), "/other/command".to_owned())]
        );
        assert_eq!(ros.log_filter("planner", "/asv_1").0, "debug");
    }

    #[test]
    fn node_scoped_rules_apply_to_their_node_only() {
        let (_, ros) = RosArgs::parse([
            "--ros-args",
            "-r",
            "asv:__ns:=/asv_3",
            "-r",
            "estimator:__node:=fuser",
            "-r",
            "asv:goal:=/x/goal",
            "-r",
            "estimator:/map:=/lake/map",
            "-r",
            "/clock:=/sim/clock",
        ])
        .expect("valid");
        let asv = ros.names_for("asv");
        assert_eq!(asv.namespace.as_deref(), Some("/asv_3"));
        assert_eq!(asv.node_name, None);
        assert_eq!(
            asv.remaps,
            vec![
                ("goal".to_owned(), "/x/goal".to_owned()),
                ("/clock".to_owned(), "/sim/clock".to_owned())
            ]
        );
        let est = ros.names_for("estimator");
        assert_eq!(est.namespace, None);
        assert_eq!(est.node_name.as_deref(), Some("fuser"));
        assert_eq!(
            est.remaps,
            vec![
                ("/map".to_owned(), "/lake/map".to_owned()),
                ("/clock".to_owned(), "/sim/clock".to_owned())
            ]
        );
    }

    #[test]
    fn logger_levels_set_the_nodes_level_and_name_the_others() {
        let (_, ros) = RosArgs::parse([
            "--ros-args",
            "--log-level",
            "warn",
            "--log-level",
            "asv_1.asv:=DEBUG",
            "--log-level",
            "rcl:=error",
            "--log-level",
            "hetpatrol_asv=trace",
        ])
        .expect("valid");
        let (filter, notes) = ros.log_filter("asv", "/asv_1");
        assert_eq!(filter, "debug,hetpatrol_asv=trace");
        assert_eq!(notes.len(), 1);
        assert!(
            notes[0].contains("rcl") && notes[0].contains("asv_1.asv"),
            "{notes:?}"
        );
        // By the bare node name too; without any, info.
        let (_, ros) = RosArgs::parse(["--ros-args", "--log-level", "asv:=fatal"]).expect("valid");
        assert_eq!(ros.log_filter("asv", "/asv_1").0, "error");
        assert_eq!(RosArgs::default().log_filter("asv", "/").0, "info");
    }

    #[test]
    fn rejects_unknown_and_malformed_arguments() {
        for bad in [
            vec!["--ros-args", "--params"],
            vec!["--ros-args", "-p", "seed=3"],
            vec!["--ros-args", "-r", "a:="],
            vec!["--ros-args", "-r", "__ns:=/bad ns"],
            vec!["--ros-args", "-r", "__node:=0node"],
            vec!["--ros-args", "--params-file"],
            vec!["--ros-args", "-r", "asv::=x"],
            vec!["--ros-args", "-r", "0asv:a:=b"],
            vec!["--ros-args", "-r", "asv:__node:=0node"],
            vec!["--ros-args", "--log-level", "loud"],
            vec!["--ros-args", "--log-level", "asv:=loud"],
        ] {
            let err = RosArgs::parse(bad.clone()).expect_err("invalid");
            assert!(matches!(err, Error::Args(_)), "{bad:?}: {err}");
        }
    }

    #[test]
    fn resolves_relative_private_and_remapped_names() {
        let remaps = vec![
            ("water_sample".to_owned(), "probe".to_owned()),
            ("/map".to_owned(), "/lake/map".to_owned()),
        ];
        assert_eq!(resolve("command", "/asv_0", "asv", &[]), "/asv_0/command");
        assert_eq!(resolve("/clock", "/asv_0", "asv", &[]), "/clock");
        assert_eq!(resolve("~/debug", "/asv_0", "asv", &[]), "/asv_0/asv/debug");
        assert_eq!(resolve("command", "/", "asv", &[]), "/command");
        assert_eq!(
            resolve("water_sample", "/asv_0", "asv", &remaps),
            "/asv_0/probe"
        );
        assert_eq!(
            resolve("/asv_0/water_sample", "/asv_0", "x", &remaps),
            "/asv_0/probe"
        );
        assert_eq!(resolve("/map", "/", "world_sim", &remaps), "/lake/map");
        assert_eq!(normalise_namespace("").as_deref().ok(), Some("/"));
    }
}
