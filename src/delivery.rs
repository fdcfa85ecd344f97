//! Delivery accounting: every sample and snapshot the world published, against what the
//! estimator admitted, per vehicle, by sequence number.
//!
//! Each side writes its own count at its end (`launch --node … --summary FILE`), outside DDS,
//! so a faulty link cannot bias the count it is judged by. A message admitted twice is
//! impossible by construction (the intake refuses repeats, counted as `duplicate`), so
//! "exactly once" reduces to: admitted == published for every vehicle.
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use hetpatrol_estimator::EstimatorNode;
use hetpatrol_shell::Rejects;
use hetpatrol_world::WorldNode;
use serde::{Deserialize, Serialize};

/// What one node counted at its end.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// `world_sim`: per agent, sequences `0..n` published.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub published: BTreeMap<String, u64>,
    /// `estimator`: per agent, distinct messages admitted.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub admitted: BTreeMap<String, u64>,
    /// `estimator`: repeats refused (a message that came again).
    #[serde(default)]
    pub duplicates: u64,
    /// `estimator`: gaps given up for good.
    #[serde(default)]
    pub lost: u64,
    /// Every refusal of the node, `topic reason` → count.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub rejects: BTreeMap<String, u64>,
}

impl Summary {
    /// The world's count.
    pub fn of_world(w: &WorldNode) -> Summary {
        Summary {
            published: w
                .published()
                .next
                .iter()
                .map(|(a, n)| (a.to_string(), u64::from(*n)))
                .collect(),
            ..Summary::default()
        }
    }

    /// The estimator's count; `rejects` are its own refusals.
    pub fn of_estimator(e: &EstimatorNode, rejects: &Rejects) -> Summary {
        let intake = e.intake();
        let counts = rejects.counts();
        Summary {
            admitted: intake
                .agents()
                .map(|a| (a.to_string(), intake.admitted(a)))
                .collect(),
            duplicates: counts
                .iter()
                .filter(|(_, k, _)| k == "duplicate")
                .map(|(_, _, n)| n)
                .sum(),
            lost: intake.lost(),
            rejects: counts
                .into_iter()
                .map(|(t, k, n)| (format!("{t} {k}"), n))
                .collect(),
            ..Summary::default()
        }
    }

    /// Writes it as JSON.
    ///
    /// # Errors
    /// When the file cannot be written.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
    }

    /// Reads one written by [`Summary::write`]; `None` when the node never wrote it (it was
    /// killed, or is still running).
    ///
    /// # Errors
    /// A file that is there but is no summary.
    pub fn read(path: &Path) -> Result<Option<Summary>> {
        match std::fs::read_to_string(path) {
            Ok(t) => serde_json::from_str(&t)
                .map(Some)
                .with_context(|| format!("{} is no node summary", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
        }
    }
}

/// One vehicle's line of the account.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Line {
    /// The vehicle.
    pub agent: String,
    /// Published by the world.
    pub published: u64,
    /// Admitted by the estimator, each once.
    pub admitted: u64,
    /// `published - admitted` (never reached the estimator).
    pub missing: u64,
}

/// The account of a run: per vehicle, and the estimator's refusals.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Account {
    /// Per vehicle.
    pub lines: Vec<Line>,
    /// Repeats the estimator refused.
    pub duplicates: u64,
    /// Published in all.
    pub published: u64,
    /// Never admitted, in all.
    pub missing: u64,
}

impl Account {
    /// Compares the world's count with the estimator's.
    pub fn of(world: &Summary, estimator: &Summary) -> Account {
        let lines: Vec<Line> = world
            .published
            .iter()
            .map(|(a, &p)| {
                let admitted = estimator.admitted.get(a).copied().unwrap_or(0);
                Line {
                    agent: a.clone(),
                    published: p,
                    admitted,
                    missing: p.saturating_sub(admitted),
                }
            })
            .collect();
        Account {
            duplicates: estimator.duplicates,
            published: lines.iter().map(|l| l.published).sum(),
            missing: lines.iter().map(|l| l.missing).sum(),
            lines,
        }
    }

    /// A table for people.
    pub fn table(&self) -> String {
        let mut s = String::from("vehicle    published  admitted  missing\n");
        for l in &self.lines {
            let _ = writeln!(
                s,
                "{:<10} {:>9} {:>9} {:>8}",
                l.agent, l.published, l.admitted, l.missing
            );
        }
        let _ = write!(
            s,
            "all        {:>9} {:>9} {:>8}   ({} repeats refused)",
            self.published,
            self.published - self.missing,
            self.missing,
            self.duplicates
        );
        s
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_account_counts_what_never_arrived() {
        let world = Summary {
            published: [("asv_0".to_owned(), 10), ("drone_0".to_owned(), 4)].into(),
            ..Summary::default()
        };
        let est = Summary {
            admitted: [("asv_0".to_owned(), 10), ("drone_0".to_owned(), 1)].into(),
            duplicates: 3,
            ..Summary::default()
        };
        let a = Account::of(&world, &est);
        assert_eq!((a.published, a.missing, a.duplicates), (14, 3, 3));
        assert_eq!(a.lines[1].missing, 3);
        assert!(a
            .table()
            .contains("drone_0            4         1        3"));
    }

    #[test]
    fn summaries_round_trip_and_a_missing_file_is_none() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.json");
        assert_eq!(Summary::read(&p).unwrap(), None);
        let s = Summary {
            admitted: [("asv_1".to_owned(), 7)].into(),
            lost: 2,
            ..Summary::default()
        };
        s.write(&p).unwrap();
        assert_eq!(Summary::read(&p).unwrap(), Some(s));
        std::fs::write(&p, "{").unwrap();
        assert!(Summary::read(&p).is_err());
    }
}
