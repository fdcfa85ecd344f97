//! The lake host of `hetpatrol launch --lake-host`: the world and the vehicles' nodes on a
//! private network namespace, the relay that is its only link to the shore, and the account
//! of what crossed it.
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use anyhow::{bail, Context, Result};
use hetpatrol_monitor::MonitorNode;
use hetpatrol_shell::Discovery;

use crate::delivery::{Account, Summary};
use crate::launch::{LaunchArgs, LaunchPlan};

/// The lake host of `--lake-host`: the namespace the world and the vehicles' nodes run in,
/// the relay that is its only link to the shore, and where the world and the estimator leave
/// their counts.
pub(crate) struct LakeHost {
    pub(crate) host: hetpatrol_radio::Host,
    relay: hetpatrol_radio::Relay,
    counts: tempfile::TempDir,
    /// `(seconds from the start, unix time, conditions)` of every change of the link.
    changes: Arc<Mutex<Vec<(f64, f64, hetpatrol_radio::Conditions)>>>,
}

impl LakeHost {
    /// Whether node `name` runs on the lake host (the rest run on the shore, here).
    pub(crate) fn is_on_lake(name: &str) -> bool {
        matches!(name, "world_sim" | "asv" | "drone_camera")
    }

    /// Where node `name` writes its delivery summary, for the nodes that count.
    pub(crate) fn summary_of(&self, name: &str) -> Option<PathBuf> {
        matches!(name, "world_sim" | "estimator")
            .then(|| self.counts.path().join(format!("{name}.json")))
    }

    /// Makes the host and the relay, before any participant of the domain exists.
    pub(crate) fn start(a: &LaunchArgs, plan: &LaunchPlan, disco: Discovery) -> Result<LakeHost> {
        if !a.processes {
            bail!("--lake-host runs each node in a process of its own: add --processes");
        }
        if disco.range != hetpatrol_shell::Range::Localhost {
            bail!(
                "--lake-host joins two loopbacks: it needs ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
            );
        }
        let schedule = hetpatrol_radio::Schedule::parse(&a.link)?;
        // Shore participants: the monitor, the estimator, the coordinator (and a recorder).
        let shore = 3 + u16::from(a.record.is_some());
        let lake = plan
            .nodes()
            .iter()
            .filter(|(_, n)| Self::is_on_lake(n))
            .count();
        if usize::from(shore) + lake > usize::from(hetpatrol_radio::SLOTS) {
            bail!(
                "--lake-host: {shore} shore and {lake} lake participants; RustDDS finds at most {} on a loopback",
                hetpatrol_radio::SLOTS
            );
        }
        let host = hetpatrol_radio::Host::new("lake")?;
        let changes = Arc::new(Mutex::new(Vec::new()));
        let log = changes.clone();
        let relay = hetpatrol_radio::Relay::start(
            &host,
            disco.domain_id,
            shore,
            schedule,
            plan.params.world.seed,
            Box::new(move |t, c| {
                let unix = hetpatrol_shell::wall_stamp().as_secs_f64();
                println!("link {t:.1} s (unix {unix:.3}): {c}");
                log.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push((t, unix, c));
            }),
        )?;
        Ok(LakeHost {
            host,
            relay,
            counts: tempfile::tempdir().context("a directory for the node counts")?,
            changes,
        })
    }

    /// Prints the delivery account, the link's counters and the time each heal took to
    /// bring every vehicle back; writes them to `--report`.
    pub(crate) fn finish(
        self,
        a: &LaunchArgs,
        plan: &LaunchPlan,
        seen: &MonitorNode,
    ) -> Result<()> {
        let read = |n: &str| -> Result<Option<Summary>> {
            self.summary_of(n).map_or(Ok(None), |p| Summary::read(&p))
        };
        let account = match (read("world_sim")?, read("estimator")?) {
            (Some(w), Some(e)) => Some(Account::of(&w, &e)),
            _ => None,
        };
        match &account {
            Some(acc) => println!(
                "delivery (samples and snapshots, by sequence):\n{}",
                acc.table()
            ),
            None => println!("delivery: no account (the world or the estimator left no count)"),
        }
        let stats = &self.relay.link().stats;
        println!("link: {stats}");
        // A heal is a change to up; the fleet is back when the coordinator counts every
        // vehicle online again (wall time only: sim stamps are no clock to measure with).
        let changes = self
            .changes
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let want = (plan.roster.asvs, plan.roster.drones);
        let mut recoveries = Vec::new();
        for w in changes.windows(2) {
            let (before, (t, unix, c)) = (&w[0].2, &w[1]);
            if !before.up && c.up && a.wall_time {
                let back = seen
                    .metrics
                    .iter()
                    .find(|m| {
                        m.stamp.as_secs_f64() >= *unix && (m.asvs_online, m.drones_online) == want
                    })
                    .map(|m| m.stamp.as_secs_f64() - unix);
                match back {
                    Some(s) => {
                        println!("link healed at {t:.1} s: every vehicle back after {s:.1} s")
                    }
                    None => println!("link healed at {t:.1} s: the fleet never came back whole"),
                }
                recoveries.push(serde_json::json!({"healed_at_s": t, "recovered_after_s": back}));
            }
        }
        if let Some(p) = &a.report {
            let [offered, delivered, lost, blocked, duplicated, reordered] = stats.totals();
            let report = serde_json::json!({
                "delivery": account,
                "link": {
                    "offered": offered, "delivered": delivered, "lost": lost, "blocked": blocked,
                    "duplicated": duplicated, "reordered": reordered,
                    "schedule": changes.iter().map(|(t, _, c)| serde_json::json!({
                        "at_s": t, "up": c.up, "loss": c.loss, "duplicate": c.duplicate, "reorder": c.reorder,
                    })).collect::<Vec<_>>(),
                },
                "recoveries": recoveries,
            });
            std::fs::write(p, serde_json::to_string_pretty(&report)?)
                .with_context(|| format!("writing {}", p.display()))?;
        }
        Ok(())
    }
}
