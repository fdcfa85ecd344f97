//! The miopic map and visited mask: what the fleet has measured, the estimator's two inputs,
//! and which cells hold an exact measurement (what a model's estimate must keep).
use hetpatrol_grid::{Disk, GridMap, Patch, Sample, Square, VisitedMask};
use serde::{Deserialize, Serialize};

/// How an ASV sample is written into the miopic map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MiopicMode {
    /// Only the sampled cell (the thesis datasets).
    None,
    /// Every water cell of the influence disk around the sample, then the exact sample cells
    /// again, so a disk never overwrites a measured cell of the same event.
    Miopic,
}

/// What a drone snapshot's values are: the truth itself, or the truth through a noise filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measurement {
    /// Unfiltered (`nonoise`): each value is the cell's truth when it was taken.
    Exact,
    /// Through a noise filter (`mean`, `fisheye`): an estimator may correct it.
    Filtered,
}

impl Measurement {
    /// The measurement kind of a drone camera's `noise_filter`.
    pub fn of_filter(noise_filter: &str) -> Measurement {
        if noise_filter == "nonoise" {
            Measurement::Exact
        } else {
            Measurement::Filtered
        }
    }
}

/// Last measured value per cell, which water cells were ever measured, and whether each
/// cell's last value is exact.
#[derive(Clone, Debug)]
pub struct Observations {
    map_shape: (usize, usize),
    miopic: Vec<f32>,
    /// Whether the cell's last written value is an exact measurement: an ASV's own sample
    /// cell or an unfiltered snapshot cell. Disk paint and filtered snapshots are not.
    exact: Vec<bool>,
    visited: VisitedMask,
    mode: MiopicMode,
    disk: Disk,
    square: Square,
}

impl Observations {
    /// Empty observations over `map`. `drone_visited_square`: drones mark their whole
    /// square as visited (water cells only), not only the centre.
    pub fn new(
        map: &GridMap,
        mode: MiopicMode,
        disk: Disk,
        square: Square,
        drone_visited_square: bool,
    ) -> Observations {
        Observations {
            map_shape: map.shape(),
            miopic: vec![0.0; map.rows() * map.cols()],
            exact: vec![false; map.rows() * map.cols()],
            visited: VisitedMask::new(map, drone_visited_square.then_some(square)),
            mode,
            disk,
            square,
        }
    }

    /// Forgets everything.
    pub fn reset(&mut self) {
        self.miopic.fill(0.0);
        self.exact.fill(false);
        self.visited.clear();
    }

    /// Writes one event's ASV samples, in order: newer overwrites older.
    pub fn ingest_samples(&mut self, map: &GridMap, samples: &[Sample]) {
        if self.mode == MiopicMode::Miopic {
            for s in samples {
                for i in self.disk.water_indices(map, s.cell) {
                    self.miopic[i] = s.value;
                    self.exact[i] = false;
                }
            }
        }
        for s in samples {
            if let Some(i) = map.index(s.cell) {
                self.miopic[i] = s.value;
                self.exact[i] = true;
            }
            self.visited.mark_sample(map, s.cell);
        }
    }

    /// Writes a drone snapshot: every in-grid cell of its square, whoever measured it before.
    pub fn ingest_snapshot(&mut self, map: &GridMap, snapshot: &Patch, kind: Measurement) {
        for k in 0..snapshot.values.len() {
            if let Some(i) = map.index(snapshot.cell(k)) {
                self.miopic[i] = snapshot.values[k];
                self.exact[i] = kind == Measurement::Exact;
            }
        }
        self.visited.mark_snapshot(map, snapshot.centre);
    }

    /// The miopic map, row-major.
    pub fn miopic(&self) -> &[f32] {
        &self.miopic
    }

    /// Whether each cell's last value is an exact measurement, row-major.
    pub fn exact(&self) -> &[bool] {
        &self.exact
    }

    /// The visited mask.
    pub fn visited(&self) -> &VisitedMask {
        &self.visited
    }

    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        self.map_shape
    }

    /// The camera square.
    pub fn square(&self) -> Square {
        self.square
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hetpatrol_grid::Cell;

    fn obs(mode: MiopicMode, square_visited: bool) -> (GridMap, Observations) {
        let map =
            GridMap::from_text("1 1 1 1 1\n1 1 1 1 1\n1 1 0 1 1\n1 1 1 1 1\n").expect("valid");
        let o = Observations::new(
            &map,
            mode,
            Disk::new(1.0).expect("r"),
            Square::new(3).expect("s"),
            square_visited,
        );
        (map, o)
    }

    #[test]
    fn only_unfiltered_snapshots_are_exact() {
        assert_eq!(Measurement::of_filter("nonoise"), Measurement::Exact);
        assert_eq!(Measurement::of_filter("mean"), Measurement::Filtered);
        assert_eq!(Measurement::of_filter("fisheye"), Measurement::Filtered);
    }

    #[test]
    fn mode_none_writes_only_sample_cells() {
        let (map, mut o) = obs(MiopicMode::None, false);
        o.ingest_samples(
            &map,
            &[Sample {
                cell: Cell::new(1, 1),
                value: 0.5,
            }],
        );
        assert_eq!(o.miopic().iter().filter(|&&v| v > 0.0).count(), 1);
        assert_eq!(o.visited().count(), 1);
    }

    #[test]
    fn mode_miopic_paints_disks_then_exact_cells() {
        let (map, mut o) = obs(MiopicMode::Miopic, false);
        let samples = [
            Sample {
                cell: Cell::new(1, 1),
                value: 0.2,
            },
            Sample {
                cell: Cell::new(1, 2),
                value: 0.8,
            },
        ];
        o.ingest_samples(&map, &samples);
        let m = o.miopic();
        // (1,1) is inside the second disk, but its own sample wins.
        assert_eq!(m[5 + 1], 0.2);
        assert_eq!(m[5 + 2], 0.8);
        assert_eq!(m[1], 0.2, "(0,1) only in the first disk");
        assert_eq!(m[2], 0.8, "(0,2) in the second");
        assert_eq!(m[2 * 5 + 2], 0.0, "land (2,2) never painted");
        assert_eq!(o.visited().count(), 2, "disks do not count as visited");
        let exact: Vec<usize> = (0..20).filter(|&i| o.exact()[i]).collect();
        assert_eq!(
            exact,
            [6, 7],
            "only the sample cells are exact, not the paint"
        );
    }

    #[test]
    fn snapshots_overwrite_and_mark_visited() {
        let (map, mut o) = obs(MiopicMode::None, true);
        o.ingest_samples(
            &map,
            &[Sample {
                cell: Cell::new(1, 1),
                value: 0.5,
            }],
        );
        let p = Patch {
            centre: Cell::new(1, 1),
            side: 3,
            values: vec![0.25; 9],
            valid: vec![true; 9],
        };
        assert!(o.exact()[5 + 1], "an ASV sample is exact");
        o.ingest_snapshot(&map, &p, Measurement::Filtered);
        assert_eq!(
            o.miopic()[5 + 1],
            0.25,
            "newer overwrites older, whoever measured"
        );
        assert!(
            !o.exact().iter().any(|&e| e),
            "a filtered snapshot replaces the exact sample by a filtered value"
        );
        assert_eq!(
            o.visited().count(),
            8,
            "the square's water cells: land (2,2) is not marked"
        );
        // At the grid corner only in-grid cells are written.
        let p = Patch {
            centre: Cell::new(3, 4),
            side: 3,
            values: vec![0.75; 9],
            valid: vec![true; 9],
        };
        o.ingest_snapshot(&map, &p, Measurement::Exact);
        assert_eq!(o.miopic()[3 * 5 + 4], 0.75);
        let exact: Vec<usize> = (0..20).filter(|&i| o.exact()[i]).collect();
        assert_eq!(
            exact,
            [13, 14, 18, 19],
            "the in-grid cells of the corner square"
        );
        let (map, mut o) = obs(MiopicMode::None, false);
        o.ingest_snapshot(&map, &p, Measurement::Exact);
        assert_eq!(o.visited().count(), 1, "centre only");
        o.reset();
        assert!(!o.exact().iter().any(|&e| e), "reset forgets exactness");
    }
}
