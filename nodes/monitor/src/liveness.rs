//! Which nodes are alive, from the status every node sends on `/diagnostics` once a second:
//! the fleet's application-level heartbeat. A node silent for [`SILENT_AFTER_S`] is reported
//! lost within seconds, where DDS itself would keep a crashed participant "alive" until its
//! lease (up to about 50 s with RustDDS's defaults) runs out.
use std::collections::{BTreeMap, BTreeSet};

/// Seconds of silence after which a node counts as lost: three missed statuses.
pub const SILENT_AFTER_S: f64 = 3.0;

/// A change in a node's liveness.
#[derive(Clone, Debug, PartialEq)]
pub enum Change {
    /// The node has been silent this long, seconds.
    Lost(String, f64),
    /// A lost node spoke again.
    Back(String),
}

/// When each node was last heard, and which are lost.
#[derive(Clone, Debug, Default)]
pub struct Liveness {
    heard: BTreeMap<String, f64>,
    lost: BTreeSet<String>,
}

impl Liveness {
    /// Node `name` spoke at wall time `t` (seconds); a lost node is back.
    pub fn heard(&mut self, name: &str, t: f64, out: &mut Vec<Change>) {
        self.heard.insert(name.to_owned(), t);
        if self.lost.remove(name) {
            out.push(Change::Back(name.to_owned()));
        }
    }

    /// Reports the nodes that fell silent by wall time `t`.
    pub fn check(&mut self, t: f64, out: &mut Vec<Change>) {
        for (name, &last) in &self.heard {
            if t - last > SILENT_AFTER_S && self.lost.insert(name.clone()) {
                out.push(Change::Lost(name.clone(), t - last));
            }
        }
    }

    /// The nodes heard at least once, by name.
    pub fn known(&self) -> impl Iterator<Item = &str> {
        self.heard.keys().map(String::as_str)
    }

    /// The nodes lost now.
    pub fn lost(&self) -> impl Iterator<Item = &str> {
        self.lost.iter().map(String::as_str)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_silent_node_is_lost_once_and_comes_back() {
        let mut l = Liveness::default();
        let mut out = Vec::new();
        l.heard("/estimator", 10.0, &mut out);
        l.heard("/coordinator", 10.0, &mut out);
        l.check(12.9, &mut out);
        assert!(out.is_empty(), "{out:?}");
        l.heard("/coordinator", 12.9, &mut out);
        l.check(13.5, &mut out);
        assert_eq!(out, [Change::Lost("/estimator".into(), 3.5)]);
        out.clear();
        l.check(20.0, &mut out);
        assert_eq!(out, [Change::Lost("/coordinator".into(), 7.1)]);
        out.clear();
        l.check(21.0, &mut out);
        assert!(out.is_empty(), "reported once: {out:?}");
        l.heard("/estimator", 22.0, &mut out);
        assert_eq!(out, [Change::Back("/estimator".into())]);
        assert_eq!(l.lost().collect::<Vec<_>>(), ["/coordinator"]);
        assert_eq!(l.known().count(), 2);
    }
}
