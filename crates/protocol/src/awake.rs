//! The clock a node judges its peers' silence by: wall time less the node's own stalls.
//!
//! A node calls a peer lost when it has heard nothing from it for a few seconds. That is only
//! evidence while the node itself was listening. A process frozen for six seconds (a laptop
//! lid, a debugger, a starved VM) wakes to find every peer "silent", although their messages
//! wait unread in its queues, and would drop the whole fleet at once. So each step of the
//! wall clock longer than [`MAX_STEP_S`] counts for [`MAX_STEP_S`] only: silence is measured
//! in time the node was running. A peer that really went away while the node slept is still
//! found, [`MAX_STEP_S`] plus its timeout after the node wakes.

/// The longest step of the wall clock that counts in full. A node's loop takes its wall time
/// at least every 50 ms; a longer gap means it was not running.
pub const MAX_STEP_S: f64 = 1.0;

/// Wall time with the node's own stalls taken out ([`AwakeClock::tick`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AwakeClock {
    wall: Option<f64>,
    awake: f64,
}

impl AwakeClock {
    /// Takes the wall time `t` (seconds) and returns the awake time. A clock going back, or
    /// a value that is not finite, moves nothing.
    pub fn tick(&mut self, t: f64) -> f64 {
        if t.is_finite() {
            match self.wall {
                Some(w) if t > w => {
                    self.awake += (t - w).min(MAX_STEP_S);
                    self.wall = Some(t);
                }
                Some(_) => {}
                None => {
                    self.awake = t;
                    self.wall = Some(t);
                }
            }
        }
        self.awake
    }

    /// The awake time now (the last [`AwakeClock::tick`]'s).
    pub fn now(&self) -> f64 {
        self.awake
    }

    /// The latest wall time taken.
    pub fn wall(&self) -> f64 {
        self.wall.unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_steps_count_in_full_and_a_stall_for_one_second() {
        let mut c = AwakeClock::default();
        assert_eq!(c.tick(10.0), 10.0, "starts at the wall time");
        assert_eq!(c.tick(10.05), 10.05);
        assert!((c.tick(10.55) - 10.55).abs() < 1e-12);
        // Frozen for six seconds: one of them counts.
        assert!((c.tick(16.55) - 11.55).abs() < 1e-12);
        assert!((c.tick(16.6) - 11.6).abs() < 1e-12);
        assert_eq!(c.wall(), 16.6);
    }

    #[test]
    fn a_clock_going_back_or_not_finite_moves_nothing() {
        let mut c = AwakeClock::default();
        c.tick(5.0);
        assert_eq!(c.tick(4.0), 5.0);
        assert_eq!(c.tick(f64::NAN), 5.0);
        assert_eq!(c.tick(f64::INFINITY), 5.0);
        assert_eq!(c.tick(5.5), 5.5, "the step from the last good time");
    }
}
