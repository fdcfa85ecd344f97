/*!
`--ros-args` parsing and name resolution, as `rcl` does it for C++ and Python nodes.

A node binary's command line is `NODE [OWN OPTIONS] [--ros-args ROS ARGS [--]]`. The ROS
arguments understood are:

| argument | meaning |
|---|---|
| `--params-file FILE` | a ROS 2 params file (node sections and the all-nodes wildcard section) |
| `-p NAME:=VALUE`, `--param NAME:=VALUE` | one parameter of this node (YAML value) |
| `-r __ns:=/NS`, `-r __node:=NAME` | namespace and node name |
| `-r FROM:=TO`, `--remap FROM:=TO` | topic remap; names may be relative to the namespace |
| `--log-level LEVEL` | tracing filter (`info`, `debug`, `hetpatrol_world=trace`…) |

Anything else after `--ros-args` is an error naming the argument, so a typo never passes
silently. Everything before `--ros-args` (and after a closing `--`) is left to the node.
*/
use std::path::PathBuf;

use crate::Error;

/// What `--ros-args` said.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `--params-file`.
    pub params_file: Option<PathBuf>,
    /// `-p name:=value`, in order.
    pub params: Vec<String>,
    /// `-r __ns:=…`, normalised to start with `/`.
    pub namespace: Option<String>,
    /// `-r __node:=…`.
    pub node_name: Option<String>,
    /// Topic remaps `(from, to)` in order, as written.
    pub remaps: Vec<(String, String)>,
    /// `--log-level`.
    pub log_level: Option<String>,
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
                "--params-file" => {
                    let v = value(&a)?;
                    if ros.params_file.is_some() {
                        return Err(bad("only one --params-file is supported".to_owned()));
                    }
                    ros.params_file = Some(PathBuf::from(v));
                }
                "-p" | "--param" => {
                    let v = value(&a)?;
                    if !v.contains(":=") {
                        return Err(bad(format!("parameter {v:?} is not NAME:=VALUE")));
                    }
                    ros.params.push(v);
                }
                "-r" | "--remap" => {
                    let v = value(&a)?;
                    let (from, to) = v
                        .split_once(":=")
                        .filter(|(f, t)| !f.is_empty() && !t.is_empty())
                        .ok_or_else(|| bad(format!("remap rule {v:?} is not FROM:=TO")))?;
                    match from {
                        "__ns" => ros.namespace = Some(normalise_namespace(to)?),
                        "__node" | "__name" => {
                            check_token(to)?;
                            ros.node_name = Some(to.to_owned());
                        }
                        _ => ros.remaps.push((from.to_owned(), to.to_owned())),
                    }
                }
                "--log-level" => ros.log_level = Some(value(&a)?),
                other => return Err(bad(format!("unknown ROS argument `{other}`"))),
            }
        }
        Ok((own, ros))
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
            "--",
            "--verbose",
        ])
        .expect("valid");
        assert_eq!(own, vec!["--duration", "5", "--verbose"]);
        assert_eq!(ros.params_file, Some(PathBuf::from("p.yaml")));
        assert_eq!(ros.params, vec!["seed:=3"]);
        assert_eq!(ros.namespace.as_deref(), Some("/asv_1"));
        assert_eq!(ros.node_name.as_deref(), Some("planner"));
        assert_eq!(
            ros.remaps,
            vec![("command".to_owned(), "/other/command".to_owned())]
        );
        assert_eq!(ros.log_level.as_deref(), Some("debug"));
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
            vec!["--ros-args", "--params-file", "a", "--params-file", "b"],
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
