//! The idleness-seeking drone planner: the photo position that pays the most per second.
//!
//! A photo at `c` resets the total idleness of the camera square around `c`; it is worth
//! `Σ_{v ∈ square(c)} w_T(v)·(ω̂(v) + λ)` over the square's water cells (eq. 9's idleness,
//! weighted by the estimate as eq. 4 weighs the ASVs'), and costs the flight from where the
//! drone is. The planner picks the water cell other than the current one with the highest
//! net worth per second of flight. A summed-area table of the per-cell worth makes every
//! square's sum O(1), so one decision is O(cells) whatever the camera's side.
//!
//! The net worth takes off what the photo's own event costs: every event ages the total
//! idleness of the whole lake by τ (SYSTEM.md §5), so a flight adds
//! `C = Σ_{v ∈ water} min(τ, 1 − w_T(v))·(ω̂(v) + λ)` of weighted idleness besides what it
//! resets. Without it (`Sky::tau` 0) the seeker favours short hops to fair squares, whose
//! many events age the lake faster than the photos reset it.
use hetpatrol_grid::{Cell, GridMap};

/// Inclusive prefix sums of a row-major field: `sat[(r + 1)·(cols + 1) + c + 1]` is the sum
/// over rows `..=r`, columns `..=c`.
#[derive(Clone, Debug, Default)]
pub struct SummedArea {
    rows: usize,
    cols: usize,
    sat: Vec<f64>,
}

impl SummedArea {
    /// The table of `values` (`rows × cols`, row-major).
    pub fn new(rows: usize, cols: usize, values: impl Fn(usize) -> f64) -> SummedArea {
        let w = cols + 1;
        let mut sat = vec![0.0; (rows + 1) * w];
        for r in 0..rows {
            let mut row = 0.0;
            for c in 0..cols {
                row += values(r * cols + c);
                sat[(r + 1) * w + c + 1] = sat[r * w + c + 1] + row;
            }
        }
        SummedArea { rows, cols, sat }
    }

    /// The sum over the square of half-side `half` around `centre`, clipped to the grid.
    pub fn square(&self, centre: Cell, half: i32) -> f64 {
        let clip = |v: i32, n: usize| v.clamp(0, n as i32) as usize;
        let (r0, r1) = (
            clip(centre.row - half, self.rows),
            clip(centre.row + half + 1, self.rows),
        );
        let (c0, c1) = (
            clip(centre.col - half, self.cols),
            clip(centre.col + half + 1, self.cols),
        );
        if r0 >= r1 || c0 >= c1 {
            return 0.0;
        }
        let w = self.cols + 1;
        self.sat[r1 * w + c1] - self.sat[r0 * w + c1] - self.sat[r1 * w + c0]
            + self.sat[r0 * w + c0]
    }
}

/// What the seeker weighs: one state of the fleet.
#[derive(Clone, Copy, Debug)]
pub struct Sky<'a> {
    /// The map.
    pub map: &'a GridMap,
    /// Total idleness `w_T`, row-major.
    pub idleness: &'a [f32],
    /// The importance estimate ω̂, row-major.
    pub importance: &'a [f32],
    /// λ (`min_information_importance`).
    pub lambda: f64,
    /// The camera's square side (odd).
    pub side: usize,
    /// Total idleness one more event adds (τ), which a photo's event costs the whole lake;
    /// 0 leaves that cost out.
    pub tau: f64,
}

/// The idleness-seeking drone planner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IdlenessSeeker;

impl IdlenessSeeker {
    /// The photo position from `from`, with `flight_s(distance in cells)` the flight's time
    /// and `taken` the squares other drones are flying to (worth nothing to this one); the
    /// current cell only on a one-cell lake. Ties go to the first cell in row-major order.
    pub fn plan(
        &self,
        sky: &Sky<'_>,
        from: Cell,
        taken: &[Cell],
        flight_s: impl Fn(f64) -> f64,
    ) -> Cell {
        let map = sky.map;
        let (rows, cols) = (map.rows(), map.cols());
        let half = (sky.side / 2) as i32;
        let in_taken = |i: usize| {
            let c = Cell::new((i / cols) as i32, (i % cols) as i32);
            taken.iter().any(|t| c.chebyshev(*t) <= half as u32)
        };
        let water = map.water_mask();
        let worth = SummedArea::new(rows, cols, |i| {
            if !water[i] || in_taken(i) {
                return 0.0;
            }
            let w = f64::from(sky.idleness.get(i).copied().unwrap_or(0.0));
            let o = f64::from(sky.importance.get(i).copied().unwrap_or(0.0));
            w * (o + sky.lambda)
        });
        let event_cost: f64 = if sky.tau > 0.0 {
            map.water_cells()
                .iter()
                .filter_map(|&c| map.index(c))
                .map(|i| {
                    let w = f64::from(sky.idleness.get(i).copied().unwrap_or(0.0));
                    let o = f64::from(sky.importance.get(i).copied().unwrap_or(0.0));
                    sky.tau.min((1.0 - w).max(0.0)) * (o + sky.lambda)
                })
                .sum()
        } else {
            0.0
        };
        let mut best: Option<(f64, Cell)> = None;
        for &c in map.water_cells() {
            if c == from {
                continue;
            }
            let t = flight_s(from.distance(c));
            let rate = if t > 0.0 {
                (worth.square(c, half) - event_cost) / t
            } else {
                f64::NEG_INFINITY
            };
            if best.is_none_or(|(b, _)| rate > b) {
                best = Some((rate, c));
            }
        }
        best.map_or(from, |(_, c)| c)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn summed_area_squares_match_direct_sums() {
        let (rows, cols) = (5, 7);
        let v = |i: usize| (i * 7 % 11) as f64;
        let sat = SummedArea::new(rows, cols, v);
        for r in -2..7 {
            for c in -2..9 {
                for half in 0..3 {
                    let mut direct = 0.0;
                    for rr in (r - half).max(0)..=(r + half).min(rows as i32 - 1) {
                        for cc in (c - half).max(0)..=(c + half).min(cols as i32 - 1) {
                            direct += v(rr as usize * cols + cc as usize);
                        }
                    }
                    let got = sat.square(Cell::new(r, c), half);
                    assert!((got - direct).abs() < 1e-9, "({r},{c}) half {half}");
                }
            }
        }
    }

    #[test]
    fn picks_the_best_worth_per_second_by_hand() {
        // A 1×9 strip, side 1 (a photo covers its own cell), λ = 0, idleness 1, flight time
        // = distance. ω̂: 3 at column 2 (2 away: 1.5/s), 5 at column 8 (8 away: 0.625/s).
        let map = GridMap::from_text("1 1 1 1 1 1 1 1 1\n").unwrap();
        let mut importance = [0.0f32; 9];
        importance[2] = 3.0;
        importance[8] = 5.0;
        let idleness = [1.0f32; 9];
        let sky = Sky {
            map: &map,
            idleness: &idleness,
            importance: &importance,
            lambda: 0.0,
            side: 1,
            tau: 0.0,
        };
        let p = IdlenessSeeker;
        assert_eq!(p.plan(&sky, Cell::new(0, 0), &[], |d| d), Cell::new(0, 2));
        // Column 2 already taken by another drone: column 8 is next best.
        assert_eq!(
            p.plan(&sky, Cell::new(0, 0), &[Cell::new(0, 2)], |d| d),
            Cell::new(0, 8)
        );
        // Never the current cell.
        assert_ne!(
            p.plan(&sky, Cell::new(0, 2), &[], |d| d.max(1.0)),
            Cell::new(0, 2)
        );
    }

    #[test]
    fn a_photos_own_event_is_costed() {
        // A 1×9 strip, side 1, λ = 0, flight time = distance, τ = 0.1. Idleness 0.5
        // everywhere (every cell ages the full 0.1 per event). ω̂: 1 at column 1 (1 away),
        // 4 at column 8 (8 away), 0 elsewhere. One event costs C = 0.1·(1 + 4) = 0.5.
        // Without the cost: column 1 pays 0.5/1 = 0.5 per s, column 8 2/8 = 0.25 per s.
        // With it: column 1 nets (0.5 − 0.5)/1 = 0, column 8 (2 − 0.5)/8 = 0.1875 per s.
        let map = GridMap::from_text("1 1 1 1 1 1 1 1 1\n").unwrap();
        let mut importance = [0.0f32; 9];
        importance[1] = 1.0;
        importance[8] = 4.0;
        let idleness = [0.5f32; 9];
        let mut sky = Sky {
            map: &map,
            idleness: &idleness,
            importance: &importance,
            lambda: 0.0,
            side: 1,
            tau: 0.0,
        };
        let p = IdlenessSeeker;
        assert_eq!(p.plan(&sky, Cell::new(0, 0), &[], |d| d), Cell::new(0, 1));
        sky.tau = 0.1;
        assert_eq!(p.plan(&sky, Cell::new(0, 0), &[], |d| d), Cell::new(0, 8));
    }
}
