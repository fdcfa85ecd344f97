//! Event timing of the heterogeneous fleet (thesis Algorithm 1, SYSTEM.md §7).
//!
//! The ASV fleet moves together and takes `movement_length` time units per move; each drone
//! flight takes `distance / speed_ratio`. The timetable holds what each agent has left to
//! do; [`Timetable::next_event`] takes the minimum, advances everyone by it and returns every
//! agent that finished (ties within [`TIE_EPSILON`] together, the ASV fleet first). One
//! call is one event, one step of the datasets and metric curves.
use serde::{Deserialize, Serialize};

/// Remaining times this close are one event: float subtraction must not split a tie.
pub const TIE_EPSILON: f64 = 1e-9;

/// Who is acting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Agent {
    /// The whole ASV fleet, which moves together (thesis Algorithm 1).
    AsvFleet,
    /// ASV `k` on its own (per-vehicle schedule).
    Asv(usize),
    /// Drone `k`.
    Drone(usize),
}

/// Pending actions and the time each has left.
#[derive(Clone, Debug, Default)]
pub struct Timetable {
    entries: Vec<(Agent, f64)>,
    now: f64,
}

/// What one event did: how much time passed and who finished.
#[derive(Clone, Debug, PartialEq)]
pub struct Due {
    /// Time since the previous event.
    pub elapsed: f64,
    /// Agents whose action finished, the ASV fleet first, then ASVs, then drones, by id.
    pub agents: Vec<Agent>,
}

impl Timetable {
    /// An empty table at time 0.
    pub fn new() -> Timetable {
        Timetable::default()
    }

    /// Schedules `agent`'s next action, taking `duration` time units. Replaces a pending one.
    pub fn insert(&mut self, agent: Agent, duration: f64) {
        let duration = if duration.is_finite() {
            duration.max(0.0)
        } else {
            0.0
        };
        match self.entries.iter_mut().find(|(a, _)| *a == agent) {
            Some(e) => e.1 = duration,
            None => self.entries.push((agent, duration)),
        }
    }

    /// Time left for `agent`, if it has a pending action.
    pub fn remaining(&self, agent: Agent) -> Option<f64> {
        self.entries.iter().find(|(a, _)| *a == agent).map(|e| e.1)
    }

    /// Forgets `agent`'s pending action.
    pub fn remove(&mut self, agent: Agent) {
        self.entries.retain(|(a, _)| *a != agent);
    }

    /// When the next pending action finishes (absolute time), if any.
    pub fn next_time(&self) -> Option<f64> {
        self.entries
            .iter()
            .map(|e| e.1)
            .reduce(f64::min)
            .map(|m| self.now + m)
    }

    /// Lets time run to `time` without an event: every pending action gets that much closer
    /// (never below zero). Earlier times are ignored.
    pub fn advance_to(&mut self, time: f64) {
        let dt = time - self.now;
        // NaN or not later: nothing to run.
        if dt.is_nan() || dt <= 0.0 {
            return;
        }
        for e in &mut self.entries {
            e.1 = (e.1 - dt).max(0.0);
        }
        self.now = time;
    }

    /// Whether `agent` has a pending action.
    pub fn contains(&self, agent: Agent) -> bool {
        self.remaining(agent).is_some()
    }

    /// Number of pending actions.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether nothing is pending.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Sim time: the sum of elapsed times so far.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// Forgets every pending action and rewinds to time 0.
    pub fn clear(&mut self) {
        self.entries.clear();
        self.now = 0.0;
    }

    /// Runs one event into `due` (reused to avoid allocation); `false` when nothing is pending.
    pub fn next_event_into(&mut self, due: &mut Due) -> bool {
        due.agents.clear();
        let Some(min) = self.entries.iter().map(|e| e.1).reduce(f64::min) else {
            due.elapsed = 0.0;
            return false;
        };
        for e in &mut self.entries {
            e.1 -= min;
            if e.1 <= TIE_EPSILON {
                due.agents.push(e.0);
            }
        }
        self.entries.retain(|e| e.1 > TIE_EPSILON);
        due.agents.sort_unstable();
        due.elapsed = min;
        self.now += min;
        true
    }

    /// Runs one event; `None` when nothing is pending.
    pub fn next_event(&mut self) -> Option<Due> {
        let mut due = Due {
            elapsed: 0.0,
            agents: Vec::new(),
        };
        self.next_event_into(&mut due).then_some(due)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thesis's Tables 1–3: speed ratio 11.67, the ASV fleet at 2, drones at 18.51 and
    /// 26.53 cells.
    #[test]
    fn thesis_tables_one_to_three() {
        let ratio = 11.67;
        let mut t = Timetable::new();
        t.insert(Agent::AsvFleet, 2.0);
        t.insert(Agent::Drone(1), 18.51 / ratio);
        t.insert(Agent::Drone(2), 26.53 / ratio);
        // Table 1.
        assert!((t.remaining(Agent::Drone(1)).expect("pending") - 1.5861).abs() < 1e-4);
        assert!((t.remaining(Agent::Drone(2)).expect("pending") - 2.2733).abs() < 1e-4);
        // Table 2: drone 1 finishes first; the others are 1.5861 closer.
        let due = t.next_event().expect("pending");
        assert_eq!(due.agents, vec![Agent::Drone(1)]);
        assert!((due.elapsed - 1.5861).abs() < 1e-4);
        assert!((t.remaining(Agent::AsvFleet).expect("pending") - 0.4139).abs() < 1e-4);
        assert!((t.remaining(Agent::Drone(2)).expect("pending") - 0.6872).abs() < 1e-4);
        assert!(!t.contains(Agent::Drone(1)));
        // Table 3: drone 1 gets a 9.54-cell flight.
        t.insert(Agent::Drone(1), 9.54 / ratio);
        assert!((t.remaining(Agent::Drone(1)).expect("pending") - 0.8174).abs() < 1e-4);
        // And the ASV fleet is next.
        let due = t.next_event().expect("pending");
        assert_eq!(due.agents, vec![Agent::AsvFleet]);
        assert!((t.now() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn ties_finish_together_asvs_first() {
        let mut t = Timetable::new();
        t.insert(Agent::Drone(0), 1.0 + 0.1 + 0.2 - 0.3);
        t.insert(Agent::AsvFleet, 1.0);
        t.insert(Agent::Drone(1), 3.0);
        let due = t.next_event().expect("pending");
        assert_eq!(due.agents, vec![Agent::AsvFleet, Agent::Drone(0)]);
        assert_eq!(t.len(), 1);
        assert!(t.next_event().is_some());
        assert!(t.next_event().is_none());
    }
}
