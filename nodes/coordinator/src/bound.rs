//! What no patrol can beat: lower bounds on the weighted idleness `Σ w·g / |water|` a fleet
//! can hold over a truth `g`, for a fleet that resets at most `C` cells per aging of the map.
//!
//! A guided planner is judged against the random fleet; these bounds say how much of the gap
//! any planner could still close, whatever its search. Both relax the fleet's motion away:
//! the vehicles may reset any `C` cells at each aging, wherever they lie.
//!
//! * [`snapshot_bound`], at one instant: the cells reset in the last aging read 0, those
//!   reset one aging before read τ, and so on, so at best the `C` most important cells read
//!   0, the next `C` read τ, …, capped at 1, and cells never reached in the agings so far
//!   read 1. No fleet holds less at that instant; one that did would have to have planned
//!   for that instant alone.
//! * [`steady_bound`], on average over a long mission: a cell visited at rate `r` (visits
//!   per aging) reads on average at least `f(r) = τ/(2r) − τ/2` (idleness growing by τ an
//!   aging from 0, evenly spaced visits, which is the least for a rate), or
//!   `1 − r/(2τ) − τ/2` below the rate at which it would reach the cap, and the rates sum
//!   to at most `C`. The least `Σ g·f(r)` under that budget comes from one Lagrange
//!   multiplier (each cell's best rate is `√(gτ/2μ)`, or 0 where `g` is too small); the
//!   dual value at any multiplier is itself a lower bound, and the bisection's best is
//!   returned. (`f` is the continuous mean less τ/2, which is at most the discrete mean of
//!   `min(1, jτ)` over a period, and convex in `r`, so the bound is exact for the relaxed
//!   problem.)
//!
//! The capacity a fleet has: every disk cell of every ASV at each aging
//! ([`Capacity::every_disk_cell`], which bounds every fleet), or only the cells a move adds to
//! its own last disk ([`Capacity::fresh_cells`]: what a fleet resets that it did not reset
//! one aging before, an idealisation that leaves out its overlaps).
use hetpatrol_grid::{Disk, Heading};

/// The cells a fleet can reset per aging of the ASV idleness, and the aging τ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capacity {
    /// Cells reset per aging, at most.
    pub cells_per_aging: f64,
    /// Idleness added per aging (the forgetting factor).
    pub tau: f64,
}

impl Capacity {
    /// `asvs` vehicles resetting every cell of their disk at every aging.
    pub fn every_disk_cell(asvs: usize, disk: &Disk, tau: f64) -> Capacity {
        Capacity {
            cells_per_aging: (asvs * disk.len()) as f64,
            tau,
        }
    }

    /// `asvs` vehicles each resetting, per move of `movement_length` cells, only the disk
    /// cells its move adds to its last disk, along the heading that adds the most.
    pub fn fresh_cells(asvs: usize, disk: &Disk, movement_length: u32, tau: f64) -> Capacity {
        let best = Heading::ALL
            .iter()
            .map(|h| {
                let (dr, dc) = h.delta();
                let l = i32::try_from(movement_length).unwrap_or(i32::MAX);
                disk.gained_by_shift(dr.saturating_mul(l), dc.saturating_mul(l))
            })
            .max()
            .unwrap_or(0);
        Capacity {
            cells_per_aging: (asvs * best) as f64,
            tau,
        }
    }
}

/// The truth of the water cells, most important first (negative values read 0): what both
/// bounds read, ranked once for as long as the truth holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranked(Vec<f64>);

impl Ranked {
    /// The truth `g` of the water cells, in any order.
    pub fn of(g: impl IntoIterator<Item = f32>) -> Ranked {
        let mut v: Vec<f64> = g.into_iter().map(|x| f64::from(x).max(0.0)).collect();
        v.sort_by(|a, b| b.total_cmp(a));
        Ranked(v)
    }
}

/// The least weighted idleness at an instant after `agings` agings, over the water cells'
/// truth `g`: the mean over `g` of `g·w` with the most important cells given the most recent
/// resets.
pub fn snapshot_bound(g: &Ranked, agings: u64, cap: Capacity) -> f64 {
    let sorted = &g.0;
    if sorted.is_empty() {
        return 0.0;
    }
    let c = cap.cells_per_aging.max(0.0);
    let sum: f64 = sorted
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            // The k-th cell was reset `slot` agings ago at the latest.
            let slot = if c > 0.0 {
                (k as f64 / c).floor()
            } else {
                f64::INFINITY
            };
            let w = if slot >= agings as f64 {
                1.0
            } else {
                (slot * cap.tau).min(1.0)
            };
            v * w
        })
        .sum();
    sum / sorted.len() as f64
}

/// The mean idleness of a cell visited `r` times per aging, at least ([module docs](self)).
fn mean_idleness(r: f64, tau: f64) -> f64 {
    if r >= tau {
        tau / (2.0 * r) - tau / 2.0
    } else {
        1.0 - r / (2.0 * tau) - tau / 2.0
    }
}

/// The least long-run mean weighted idleness over the water cells' truth `g`.
pub fn steady_bound(g: &Ranked, cap: Capacity) -> f64 {
    let g = &g.0;
    let n = g.len();
    if n == 0 {
        return 0.0;
    }
    let tau = cap.tau;
    let c = cap.cells_per_aging.max(0.0);
    // Every cell's best rate for multiplier `mu`, and the dual value there.
    let dual = |mu: f64| -> (f64, f64) {
        let (mut rates, mut value) = (0.0, 0.0);
        for &gi in g {
            let r = if mu <= 0.0 {
                1.0
            } else if mu >= gi / (2.0 * tau) {
                0.0
            } else {
                (gi * tau / (2.0 * mu)).sqrt().clamp(tau, 1.0)
            };
            rates += r;
            value += gi * mean_idleness(r, tau) + mu * r;
        }
        (rates, value - mu * c)
    };
    let (rates, value) = dual(0.0);
    if rates <= c {
        // Enough capacity to visit every cell every aging.
        return value / n as f64;
    }
    // Ranked: the first is the largest.
    let gmax = g.first().copied().unwrap_or(0.0);
    let (mut lo, mut hi) = (0.0, gmax / (2.0 * tau) + 1.0);
    let mut best = f64::NEG_INFINITY;
    for _ in 0..100 {
        let mu = 0.5 * (lo + hi);
        let (rates, value) = dual(mu);
        best = best.max(value);
        if rates > c {
            lo = mu;
        } else {
            hi = mu;
        }
    }
    best.max(0.0) / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    const TAU: f64 = 0.01;

    #[test]
    fn snapshot_gives_the_most_important_cells_the_latest_resets() {
        // Five cells, two resets an aging: by hand, the two largest read 0, the next two
        // read τ, the last 2τ; mean (0.9·0 + 0.8·0 + 0.5·0.01 + 0.4·0.01 + 0.1·0.02) / 5.
        let g = Ranked::of([0.1, 0.9, 0.4, 0.8, 0.5]);
        let cap = Capacity {
            cells_per_aging: 2.0,
            tau: TAU,
        };
        let want = (0.5 * 0.01 + 0.4 * 0.01 + 0.1 * 0.02) / 5.0;
        assert!((snapshot_bound(&g, 10, cap) - want).abs() < 1e-7);
        // After one aging only the two cells reset in it read below 1.
        let want = (0.5 + 0.4 + 0.1) / 5.0;
        assert!((snapshot_bound(&g, 1, cap) - want).abs() < 1e-7);
    }

    #[test]
    fn steady_state_of_a_uniform_truth_is_even_visits() {
        // 100 cells of g = 0.5, 10 resets an aging: by symmetry every cell is visited every
        // 10 agings, r = 0.1, and reads on average τ/(2r) − τ/2 = 0.05 − 0.005 = 0.045.
        let g = Ranked::of(vec![0.5f32; 100]);
        let cap = Capacity {
            cells_per_aging: 10.0,
            tau: TAU,
        };
        let b = steady_bound(&g, cap);
        assert!((b - 0.5 * 0.045).abs() < 1e-6, "{b}");
    }

    #[test]
    fn steady_state_leaves_unimportant_cells_and_spends_on_the_rest() {
        // Ten cells of 1.0 and ninety of 0: everything goes to the ten (r = 1/2 each with 5
        // resets an aging: τ/(2·0.5) − τ/2 = 0.005), the rest read 1 at no cost.
        let mut g = vec![0.0f32; 100];
        g[..10].fill(1.0);
        let g = Ranked::of(g);
        let cap = Capacity {
            cells_per_aging: 5.0,
            tau: TAU,
        };
        let b = steady_bound(&g, cap);
        assert!((b - 10.0 * 0.005 / 100.0).abs() < 1e-6, "{b}");
        // With no capacity at all, every cell stays at the cap (less the τ/2 of the relaxed
        // mean).
        let none = Capacity {
            cells_per_aging: 0.0,
            tau: TAU,
        };
        let b = steady_bound(&g, none);
        assert!((b - 0.1 * (1.0 - TAU / 2.0)).abs() < 1e-6, "{b}");
    }

    #[test]
    fn a_fleet_never_beats_the_bounds_of_its_capacity() {
        // A round robin over 30 cells, 3 a step, is a real schedule: after a long run its
        // weighted idleness, sampled every step, is at least both bounds.
        let g: Vec<f32> = (0..30).map(|i| ((i * 7) % 11) as f32 / 10.0).collect();
        let ranked = Ranked::of(g.iter().copied());
        let cap = Capacity {
            cells_per_aging: 3.0,
            tau: 0.05,
        };
        let mut w = vec![1.0f32; 30];
        let (mut sum, mut samples) = (0.0, 0);
        for step in 0..400u64 {
            for v in &mut w {
                *v = (*v + 0.05).min(1.0);
            }
            for k in 0..3 {
                w[((step * 3 + k) % 30) as usize] = 0.0;
            }
            let now: f64 = w
                .iter()
                .zip(&g)
                .map(|(&a, &b)| f64::from(a * b))
                .sum::<f64>()
                / 30.0;
            assert!(
                now + 1e-9 >= snapshot_bound(&ranked, step + 1, cap),
                "step {step}"
            );
            if step >= 100 {
                sum += now;
                samples += 1;
            }
        }
        assert!(sum / f64::from(samples) + 1e-9 >= steady_bound(&ranked, cap));
    }

    #[test]
    fn fresh_cells_of_the_radius_two_disk() {
        // The radius-2 disk (13 cells) moved 2 cells: 8 new cells straight, 10 diagonally
        // (counted by hand on the plus-shaped disk).
        let disk = Disk::new(2.0).expect("valid");
        assert_eq!(disk.gained_by_shift(0, 2), 8);
        assert_eq!(disk.gained_by_shift(2, 2), 10);
        let cap = Capacity::fresh_cells(4, &disk, 2, TAU);
        assert_eq!(cap.cells_per_aging, 40.0);
        assert_eq!(
            Capacity::every_disk_cell(4, &disk, TAU).cells_per_aging,
            52.0
        );
    }
}
