//! What the link does to each datagram: the conditions, their schedule, and the seeded
//! per-channel decisions. Pure: no sockets, no clocks.
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The link's state: probabilities per datagram, and whether it is up at all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditions {
    /// Probability that a datagram is dropped.
    pub loss: f64,
    /// Probability that a datagram that gets through arrives twice.
    pub duplicate: f64,
    /// Probability that a datagram is held back and sent after the next one.
    pub reorder: f64,
    /// `false` during a partition: nothing gets through.
    pub up: bool,
}

impl Default for Conditions {
    fn default() -> Conditions {
        Conditions {
            loss: 0.0,
            duplicate: 0.0,
            reorder: 0.0,
            up: true,
        }
    }
}

impl fmt::Display for Conditions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.up {
            return write!(f, "down");
        }
        write!(
            f,
            "up, loss {:.0}%, dup {:.0}%, reorder {:.0}%",
            100.0 * self.loss,
            100.0 * self.duplicate,
            100.0 * self.reorder
        )
    }
}

/// A malformed `--link` spec.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("link spec {spec:?}: {why} (e.g. loss=0.3,dup=0.05,reorder=0.05 or 20:down or 50:up)")]
pub struct SpecError {
    spec: String,
    why: String,
}

/// One change of the conditions: only what the spec names.
#[derive(Clone, Debug, Default, PartialEq)]
struct Change {
    loss: Option<f64>,
    duplicate: Option<f64>,
    reorder: Option<f64>,
    up: Option<bool>,
}

impl Change {
    fn parse(spec: &str) -> Result<Change, SpecError> {
        let err = |why: String| SpecError {
            spec: spec.to_owned(),
            why,
        };
        let mut c = Change::default();
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            match part {
                "down" => c.up = Some(false),
                "up" => c.up = Some(true),
                "clear" => {
                    c = Change {
                        loss: Some(0.0),
                        duplicate: Some(0.0),
                        reorder: Some(0.0),
                        up: Some(true),
                    }
                }
                _ => {
                    let (k, v) = part.split_once('=').ok_or_else(|| {
                        err(format!("{part:?} is not key=value, down, up or clear"))
                    })?;
                    let p: f64 = v
                        .trim()
                        .trim_end_matches('%')
                        .parse()
                        .map_err(|_| err(format!("{v:?} is not a number")))?;
                    let p = if v.trim().ends_with('%') {
                        p / 100.0
                    } else {
                        p
                    };
                    if !(0.0..=1.0).contains(&p) {
                        return Err(err(format!("{k} {p} is not a probability in 0..=1")));
                    }
                    match k.trim() {
                        "loss" => c.loss = Some(p),
                        "dup" | "duplicate" => c.duplicate = Some(p),
                        "reorder" => c.reorder = Some(p),
                        other => {
                            return Err(err(format!("unknown key {other:?} (loss, dup, reorder)")))
                        }
                    }
                }
            }
        }
        if c == Change::default() {
            return Err(err("says nothing".into()));
        }
        Ok(c)
    }

    fn apply(&self, c: &mut Conditions) {
        if let Some(v) = self.loss {
            c.loss = v;
        }
        if let Some(v) = self.duplicate {
            c.duplicate = v;
        }
        if let Some(v) = self.reorder {
            c.reorder = v;
        }
        if let Some(v) = self.up {
            c.up = v;
        }
    }
}

/// When the conditions change: `[SECONDS:]SPEC` entries, seconds from the start.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Schedule {
    /// `(seconds, change)`, sorted by time.
    events: Vec<(f64, Change)>,
}

impl Schedule {
    /// Parses `--link` entries: `loss=0.3` (from the start), `20:down`, `50:up,loss=0`.
    ///
    /// # Errors
    /// [`SpecError`] naming the entry.
    pub fn parse<S: AsRef<str>>(entries: &[S]) -> Result<Schedule, SpecError> {
        let mut events = Vec::new();
        for e in entries {
            let e = e.as_ref().trim();
            let (at, spec) = match e.split_once(':') {
                Some((t, s)) => {
                    let t = t.trim().trim_end_matches('s');
                    let at: f64 = t.parse().map_err(|_| SpecError {
                        spec: e.to_owned(),
                        why: format!("{t:?} is not a time in seconds"),
                    })?;
                    if !(at.is_finite() && at >= 0.0) {
                        return Err(SpecError {
                            spec: e.to_owned(),
                            why: "the time must be >= 0".into(),
                        });
                    }
                    (at, s)
                }
                None => (0.0, e),
            };
            events.push((at, Change::parse(spec)?));
        }
        // Stable: entries at one time apply in the order given.
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Schedule { events })
    }

    /// The times at which something changes, in order.
    pub fn times(&self) -> Vec<f64> {
        self.events.iter().map(|(t, _)| *t).collect()
    }

    /// The conditions in force `elapsed` seconds after the start.
    pub fn at(&self, elapsed: f64) -> Conditions {
        let mut c = Conditions::default();
        for (_, ch) in self.events.iter().take_while(|(t, _)| *t <= elapsed) {
            ch.apply(&mut c);
        }
        c
    }

    /// Whether the link is ever anything but clean.
    pub fn is_clean(&self) -> bool {
        self.events
            .iter()
            .all(|(t, _)| self.at(*t) == Conditions::default())
    }
}

/// Counters of what the link did, over both directions.
#[derive(Debug, Default)]
pub struct LinkStats {
    /// Datagrams offered to the link.
    pub offered: AtomicU64,
    /// Datagrams delivered (duplicates counted once per copy).
    pub delivered: AtomicU64,
    /// Dropped by loss.
    pub lost: AtomicU64,
    /// Dropped because the link was down.
    pub blocked: AtomicU64,
    /// Extra copies sent.
    pub duplicated: AtomicU64,
    /// Held back and sent after a later one.
    pub reordered: AtomicU64,
}

impl LinkStats {
    /// `(offered, delivered, lost, blocked, duplicated, reordered)`.
    pub fn totals(&self) -> [u64; 6] {
        [
            &self.offered,
            &self.delivered,
            &self.lost,
            &self.blocked,
            &self.duplicated,
            &self.reordered,
        ]
        .map(|c| c.load(Ordering::Relaxed))
    }
}

impl fmt::Display for LinkStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [o, d, l, b, du, r] = self.totals();
        write!(
            f,
            "{o} datagrams offered, {d} delivered, {l} lost, {b} blocked by a partition, {du} duplicated, {r} reordered"
        )
    }
}

/// The link shared by every relay channel: its conditions now and its counters.
#[derive(Debug, Default)]
pub struct Link {
    conditions: Mutex<Conditions>,
    /// What it did so far.
    pub stats: LinkStats,
}

impl Link {
    /// The conditions now.
    pub fn conditions(&self) -> Conditions {
        *self.conditions.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Sets the conditions.
    pub fn set(&self, c: Conditions) {
        *self.conditions.lock().unwrap_or_else(|p| p.into_inner()) = c;
    }
}

/// One direction of one relayed port: decides each datagram's fate with its own seeded
/// random stream, so a run's decisions depend only on the seed and the traffic.
#[derive(Debug)]
pub struct Channel<T> {
    rng: ChaCha8Rng,
    held: Option<T>,
}

impl<T: Clone> Channel<T> {
    /// A channel with its own stream.
    pub fn new(seed: u64) -> Channel<T> {
        Channel {
            rng: ChaCha8Rng::seed_from_u64(seed),
            held: None,
        }
    }

    /// What to send now, in order, for datagram `d` under `c`; counts it in `stats`.
    pub fn pass(&mut self, c: &Conditions, d: T, stats: &LinkStats) -> Vec<T> {
        stats.offered.fetch_add(1, Ordering::Relaxed);
        if !c.up {
            stats.blocked.fetch_add(1, Ordering::Relaxed);
            if self.held.take().is_some() {
                stats.blocked.fetch_add(1, Ordering::Relaxed);
            }
            return Vec::new();
        }
        // Every roll is drawn for every datagram, so one probability does not shift the
        // stream of another.
        let (lose, dup, hold) = (
            self.rng.gen::<f64>() < c.loss,
            self.rng.gen::<f64>() < c.duplicate,
            self.rng.gen::<f64>() < c.reorder,
        );
        if lose {
            stats.lost.fetch_add(1, Ordering::Relaxed);
            return Vec::new();
        }
        if hold && self.held.is_none() {
            stats.reordered.fetch_add(1, Ordering::Relaxed);
            self.held = Some(d);
            return Vec::new();
        }
        let mut out = vec![d];
        if dup {
            stats.duplicated.fetch_add(1, Ordering::Relaxed);
            out.push(out[0].clone());
        }
        out.extend(self.held.take());
        stats
            .delivered
            .fetch_add(out.len() as u64, Ordering::Relaxed);
        out
    }

    /// The datagram held back, if any: sent when no later one came in time.
    pub fn flush(&mut self, stats: &LinkStats) -> Option<T> {
        let d = self.held.take();
        if d.is_some() {
            stats.delivered.fetch_add(1, Ordering::Relaxed);
        }
        d
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn run(c: Conditions, n: u32, seed: u64) -> (Vec<u32>, LinkStats) {
        let stats = LinkStats::default();
        let mut ch = Channel::new(seed);
        let mut out = Vec::new();
        for i in 0..n {
            out.extend(ch.pass(&c, i, &stats));
        }
        out.extend(ch.flush(&stats));
        (out, stats)
    }

    #[test]
    fn a_clean_link_passes_everything_in_order() {
        let (out, stats) = run(Conditions::default(), 1000, 1);
        assert_eq!(out, (0..1000).collect::<Vec<_>>());
        assert_eq!(stats.totals(), [1000, 1000, 0, 0, 0, 0]);
    }

    #[test]
    fn loss_drops_its_share_within_binomial_bounds() {
        // n = 100 000 at p = 0.3: sd = sqrt(n p (1-p)) = 144.9; 5 sd is 725.
        let c = Conditions {
            loss: 0.3,
            ..Conditions::default()
        };
        let (out, stats) = run(c, 100_000, 7);
        let lost = stats.lost.load(Ordering::Relaxed);
        assert!((30_000 - 725..=30_000 + 725).contains(&lost), "{lost}");
        assert_eq!(out.len() as u64, 100_000 - lost);
        assert!(out.windows(2).all(|w| w[0] < w[1]), "order kept");
    }

    #[test]
    fn a_partition_passes_nothing_and_drops_what_was_held() {
        let stats = LinkStats::default();
        let mut ch = Channel::new(3);
        let always = Conditions {
            reorder: 1.0,
            ..Conditions::default()
        };
        assert!(ch.pass(&always, 1u8, &stats).is_empty(), "held");
        let down = Conditions {
            up: false,
            ..Conditions::default()
        };
        assert!(ch.pass(&down, 2, &stats).is_empty());
        assert_eq!(
            ch.flush(&stats),
            None,
            "the held one went down with the link"
        );
        assert_eq!(stats.blocked.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn reordering_swaps_neighbours_and_duplication_repeats() {
        let stats = LinkStats::default();
        let mut ch = Channel::new(5);
        let hold = Conditions {
            reorder: 1.0,
            ..Conditions::default()
        };
        assert!(ch.pass(&hold, 1u8, &stats).is_empty());
        // While one is held, the next goes first and the held one after it.
        assert_eq!(ch.pass(&hold, 2, &stats), vec![2, 1]);
        let dup = Conditions {
            duplicate: 1.0,
            ..Conditions::default()
        };
        assert_eq!(ch.pass(&dup, 3, &stats), vec![3, 3]);
        assert_eq!(stats.totals(), [3, 4, 0, 0, 1, 1]);
    }

    #[test]
    fn the_same_seed_decides_the_same() {
        let c = Conditions {
            loss: 0.2,
            duplicate: 0.1,
            reorder: 0.1,
            up: true,
        };
        assert_eq!(run(c, 5000, 11).0, run(c, 5000, 11).0);
        assert_ne!(run(c, 5000, 11).0, run(c, 5000, 12).0);
    }

    #[test]
    fn a_schedule_applies_changes_in_time_order() {
        let s = Schedule::parse(&["50:up", "loss=0.3,dup=5%", "20:down", "60:clear"]).unwrap();
        assert_eq!(s.times(), vec![0.0, 20.0, 50.0, 60.0]);
        let lossy = Conditions {
            loss: 0.3,
            duplicate: 0.05,
            ..Conditions::default()
        };
        assert_eq!(s.at(0.0), lossy);
        assert_eq!(s.at(19.9), lossy);
        assert_eq!(s.at(20.0), Conditions { up: false, ..lossy });
        assert_eq!(s.at(55.0), lossy, "the heal restores the loss it had");
        assert_eq!(s.at(61.0), Conditions::default());
        assert!(!s.is_clean());
        assert!(Schedule::parse(&["10:clear"]).unwrap().is_clean());
    }

    #[test]
    fn bad_specs_are_refused_with_their_reason() {
        for (spec, why) in [
            ("loss=1.5", "probability"),
            ("loss=x", "not a number"),
            ("jitter=0.1", "unknown key"),
            ("sideways", "not key=value"),
            ("x:down", "not a time"),
            ("-3:down", ">= 0"),
            ("", "says nothing"),
        ] {
            let e = Schedule::parse(&[spec]).unwrap_err().to_string();
            assert!(e.contains(why), "{spec}: {e}");
        }
    }
}
