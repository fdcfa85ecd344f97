//! The Shekel ground truth: algae concentration as a sum of peaks (SYSTEM.md §2).
//!
//! `f(p) = Σ_i 1 / (C_i + ‖p − A_i‖²)` over water cells, min–max normalised to [0, 1] over
//! water, 0 on land. Coordinates are in Shekel units over the map's grid, whose shorter side
//! spans 10 units, and peak centres are uniform over the whole grid: the reference's box
//! (`[cols/rows·10, 10]` on its 57×60 grid), so peaks have its widths in cells and can sit
//! over the shore. Both axes are scaled by the same factor; the reference divides the row
//! axis by the column count, a defect we do not reproduce, which leaves its peaks 5% wider
//! north–south than ours.
use hetpatrol_grid::{Cell, Field, GridMap};
use hetpatrol_params::Invalid;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Span of the grid's shorter side, in Shekel units.
const SHORT_SIDE_UNITS: f64 = 10.0;

/// Ground-truth parameters (`world_sim.ground_truth.*`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShekelParams {
    /// Peaks are drawn uniformly from `1..=max_peaks`.
    pub max_peaks: u32,
    /// Peaks drift every step.
    pub dynamic: bool,
    /// Drift time step: each step moves a centre by `dt · U(−0.5, 0.5) · box · 0.9` per axis.
    pub dt: f64,
    /// Every this many steps a peak is added or removed (coin flip); 0 = never.
    pub peak_change: u32,
}

impl Default for ShekelParams {
    fn default() -> Self {
        ShekelParams {
            max_peaks: 6,
            dynamic: false,
            dt: 0.1,
            peak_change: 0,
        }
    }
}

impl ShekelParams {
    /// Whether the truth changes during an episode (drift, or peaks that come and go).
    pub fn changes(&self) -> bool {
        self.dynamic || self.peak_change > 0
    }

    /// Range checks, naming parameters under `ground_truth.`.
    pub fn validate(&self) -> Result<(), Invalid> {
        if !(1..=64).contains(&self.max_peaks) {
            return Err(Invalid::new(
                "ground_truth.max_peaks",
                self.max_peaks,
                "must be in [1, 64]",
            ));
        }
        if !self.dt.is_finite() || self.dt < 0.0 || self.dt > 10.0 {
            return Err(Invalid::new(
                "ground_truth.dt",
                self.dt,
                "must be in [0, 10]",
            ));
        }
        Ok(())
    }
}

/// One Shekel peak: centre `(x, y)` in Shekel units and width `c` (height `1/c`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Centre, east axis (columns).
    pub x: f64,
    /// Centre, south axis (rows).
    pub y: f64,
    /// Width; the peak's height is `1/c`.
    pub c: f64,
}

/// The ground-truth field over a lake and the state that moves it.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    params: ShekelParams,
    rows: usize,
    cols: usize,
    /// Row-major index and Shekel coordinates of every water cell.
    water: Vec<(usize, f64, f64)>,
    /// Extent of the grid in Shekel units, `(x, y)`: where peak centres are drawn.
    extent: (f64, f64),
    peaks: Vec<Peak>,
    field: Field,
    raw: Vec<f64>,
    rng: ChaCha8Rng,
    steps: u64,
}

impl GroundTruth {
    /// Draws a new ground truth over `map` from `seed`.
    pub fn new(map: &GridMap, params: ShekelParams, seed: u64) -> GroundTruth {
        let h = map.rows() as f64;
        let w = map.cols() as f64;
        let scale = SHORT_SIDE_UNITS / h.min(w);
        let water = map
            .water_cells()
            .iter()
            .map(|c| {
                let i = c.row as usize * map.cols() + c.col as usize;
                (i, f64::from(c.col) * scale, f64::from(c.row) * scale)
            })
            .collect::<Vec<_>>();
        let mut gt = GroundTruth {
            params,
            rows: map.rows(),
            cols: map.cols(),
            raw: vec![0.0; water.len()],
            water,
            extent: (w * scale, h * scale),
            peaks: Vec::new(),
            field: Field::zeros(map.shape()),
            rng: ChaCha8Rng::seed_from_u64(seed),
            steps: 0,
        };
        let n = gt.rng.gen_range(1..=gt.params.max_peaks);
        for _ in 0..n {
            let p = gt.random_peak();
            gt.peaks.push(p);
        }
        gt.recompute();
        gt
    }

    fn random_peak(&mut self) -> Peak {
        Peak {
            x: self.rng.gen::<f64>() * self.extent.0,
            y: self.rng.gen::<f64>() * self.extent.1,
            c: 2.0 * self.rng.gen::<f64>() + 0.5,
        }
    }

    /// Replaces the peaks (tests, replays) and recomputes the field.
    pub fn set_peaks(&mut self, peaks: Vec<Peak>) {
        self.peaks = peaks;
        self.recompute();
    }

    fn recompute(&mut self) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (k, &(_, x, y)) in self.water.iter().enumerate() {
            let mut f = 0.0;
            for p in &self.peaks {
                let dx = x - p.x;
                let dy = y - p.y;
                f += 1.0 / (p.c + dx * dx + dy * dy);
            }
            self.raw[k] = f;
            lo = lo.min(f);
            hi = hi.max(f);
        }
        let span = hi - lo;
        let out = self
            .field
            .as_slice_mut()
            .expect("a freshly built field is contiguous");
        for (k, &(i, _, _)) in self.water.iter().enumerate() {
            // A flat field (one water cell, or no peak) is uniformly 0: nothing stands out.
            out[i] = if span > 0.0 {
                ((self.raw[k] - lo) / span) as f32
            } else {
                0.0
            };
        }
    }

    /// The normalised field, land 0.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// The field as a row-major slice.
    pub fn values(&self) -> &[f32] {
        self.field
            .as_slice()
            .expect("the field is built contiguous and never reshaped")
    }

    /// The value at `cell`; 0 off the grid and on land.
    pub fn value(&self, cell: Cell) -> f32 {
        if cell.row < 0
            || cell.col < 0
            || cell.row as usize >= self.rows
            || cell.col as usize >= self.cols
        {
            return 0.0;
        }
        self.values()[cell.row as usize * self.cols + cell.col as usize]
    }

    /// The current peaks.
    pub fn peaks(&self) -> &[Peak] {
        &self.peaks
    }

    /// The parameters.
    pub fn params(&self) -> &ShekelParams {
        &self.params
    }

    /// Adds a random peak.
    pub fn add_peak(&mut self) {
        let p = self.random_peak();
        self.peaks.push(p);
        self.recompute();
    }

    /// Removes a random peak; keeps the last one. Returns whether one was removed.
    pub fn remove_peak(&mut self) -> bool {
        if self.peaks.len() < 2 {
            return false;
        }
        let k = self.rng.gen_range(0..self.peaks.len());
        self.peaks.remove(k);
        self.recompute();
        true
    }

    /// Advances the truth by one event: drift when dynamic, then a peak change every
    /// `peak_change` steps. The field read during event `t` is the one before its step.
    pub fn step(&mut self) {
        self.steps += 1;
        let mut changed = false;
        if self.params.dynamic {
            let (ex, ey) = self.extent;
            let dt = self.params.dt;
            for k in 0..self.peaks.len() {
                let ux: f64 = self.rng.gen::<f64>() - 0.5;
                let uy: f64 = self.rng.gen::<f64>() - 0.5;
                self.peaks[k].x += dt * ux * ex * 0.9;
                self.peaks[k].y += dt * uy * ey * 0.9;
            }
            changed = true;
        }
        let pc = u64::from(self.params.peak_change);
        if pc > 0 && self.steps % pc == 0 {
            if self.rng.gen::<bool>() {
                let p = self.random_peak();
                self.peaks.push(p);
            } else if self.peaks.len() >= 2 {
                let k = self.rng.gen_range(0..self.peaks.len());
                self.peaks.remove(k);
            }
            changed = true;
        }
        if changed {
            self.recompute();
        }
    }

    /// Steps taken since the truth was drawn.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lake() -> GridMap {
        GridMap::from_text(&"0 1 1 1 1 1 1 1 1 1 1 0\n".repeat(10)).expect("valid")
    }

    #[test]
    fn field_matches_the_formula_and_is_normalised() {
        let map = lake();
        let mut gt = GroundTruth::new(&map, ShekelParams::default(), 1);
        gt.set_peaks(vec![
            Peak {
                x: 0.0,
                y: 0.0,
                c: 1.0,
            },
            Peak {
                x: 9.0,
                y: 4.0,
                c: 2.0,
            },
        ]);
        // A 10 × 12 grid: the shorter side is 10 cells, so 1 unit per cell, counted from
        // the grid's corner (the land column 0 included).
        let f = |x: f64, y: f64| {
            1.0 / (1.0 + x * x + y * y) + 1.0 / (2.0 + (x - 9.0).powi(2) + (y - 4.0).powi(2))
        };
        let vals: Vec<f64> = (0..10)
            .flat_map(|r| (1..=10).map(move |c| f(f64::from(c), f64::from(r))))
            .collect();
        let lo = vals.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let expect = (f(4.0, 2.0) - lo) / (hi - lo);
        assert!((f64::from(gt.value(Cell::new(2, 4))) - expect).abs() < 1e-6);
        assert_eq!(gt.value(Cell::new(2, 0)), 0.0, "land is 0");
        assert_eq!(gt.value(Cell::new(-1, 3)), 0.0, "off the grid is 0");
        let max = gt.values().iter().cloned().fold(0.0f32, f32::max);
        assert!((max - 1.0).abs() < 1e-6);
    }

    #[test]
    fn centres_are_uniform_over_the_reference_box() {
        // On the reference's 57 × 60 grid its centres are `rand(n, 2) · [60/57·10, 10]`
        // (reference notes §2.1): the whole grid, the shore included.
        let map = GridMap::from_text(&format!("{}\n", vec!["1"; 60].join(" ")).repeat(57))
            .expect("valid");
        let (xs, ys): (Vec<f64>, Vec<f64>) = (0..300)
            .flat_map(|seed| {
                GroundTruth::new(&map, ShekelParams::default(), seed)
                    .peaks()
                    .to_vec()
            })
            .map(|p| (p.x, p.y))
            .unzip();
        let (bx, by) = (60.0 / 57.0 * 10.0, 10.0);
        assert!(xs.iter().all(|x| (0.0..bx).contains(x)));
        assert!(ys.iter().all(|y| (0.0..by).contains(y)));
        let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
        let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
        // Over about a thousand draws each end of the box is reached to within 1%.
        assert!(max(&xs) > 0.99 * bx && min(&xs) < 0.01 * bx);
        assert!(max(&ys) > 0.99 * by && min(&ys) < 0.01 * by);
        // The cell (r, c) sits at (c, r) · 10/57: the last row at 56·10/57, not 56·10/60.
        let mut gt = GroundTruth::new(&map, ShekelParams::default(), 0);
        gt.set_peaks(vec![Peak {
            x: 0.0,
            y: 56.0 * 10.0 / 57.0,
            c: 1.0,
        }]);
        assert_eq!(gt.value(Cell::new(56, 0)), 1.0, "the peak's own cell");
    }

    #[test]
    fn deterministic_for_a_seed_and_bounded() {
        let map = lake();
        let p = ShekelParams {
            dynamic: true,
            peak_change: 3,
            ..ShekelParams::default()
        };
        let mut a = GroundTruth::new(&map, p.clone(), 9);
        let mut b = GroundTruth::new(&map, p, 9);
        for _ in 0..20 {
            a.step();
            b.step();
            assert_eq!(a.values(), b.values());
            assert!(a.values().iter().all(|v| (0.0..=1.0).contains(v)));
            assert!(!a.peaks().is_empty());
        }
        let c = GroundTruth::new(&map, ShekelParams::default(), 10);
        assert_ne!(a.peaks(), c.peaks());
    }

    #[test]
    fn peaks_are_added_and_removed_but_never_below_one() {
        let map = lake();
        let mut gt = GroundTruth::new(&map, ShekelParams::default(), 3);
        gt.set_peaks(vec![Peak {
            x: 1.0,
            y: 1.0,
            c: 1.0,
        }]);
        assert!(!gt.remove_peak());
        gt.add_peak();
        assert_eq!(gt.peaks().len(), 2);
        assert!(gt.remove_peak());
        assert_eq!(gt.peaks().len(), 1);
        let p = ShekelParams {
            peak_change: 1,
            ..ShekelParams::default()
        };
        let mut gt = GroundTruth::new(&map, p, 4);
        for _ in 0..200 {
            gt.step();
            assert!(!gt.peaks().is_empty());
        }
    }

    #[test]
    fn static_truth_does_not_move() {
        let map = lake();
        let mut gt = GroundTruth::new(&map, ShekelParams::default(), 5);
        let before = gt.values().to_vec();
        gt.step();
        assert_eq!(gt.values(), &before[..]);
    }
}
