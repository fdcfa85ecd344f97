//! The miopic map and visited mask: what the fleet has measured, the estimator's two inputs,
//! and which cells hold an exact measurement (what a model's estimate must keep).
use hetpatrol_grid::{fisheye_sharp_centre, Disk, GridMap, Patch, Sample, Square, VisitedMask};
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
    /// A fish-eye camera of sharp side `inner`: the centre block
    /// ([`fisheye_sharp_centre`]) is exact, the ring around it blurred.
    SharpCentre {
        /// The `fisheye_side` parameter of the camera.
        inner: usize,
    },
    /// Through a noise filter that touches every cell (`mean`): an estimator may correct it.
    Filtered,
}

impl Measurement {
    /// The measurement kind of a drone camera's `noise_filter` and `fisheye_side`.
    pub fn of_filter(noise_filter: &str, fisheye_side: usize) -> Measurement {
        match noise_filter {
            "nonoise" => Measurement::Exact,
            "fisheye" => Measurement::SharpCentre {
                inner: fisheye_side,
            },
            _ => Measurement::Filtered,
        }
    }

    /// Whether position `k` of a row-major `side`-wide snapshot holds an exact value.
    fn is_exact(self, side: usize, k: usize) -> bool {
        match self {
            Measurement::Exact => true,
            Measurement::Filtered => false,
            Measurement::SharpCentre { inner } => fisheye_sharp_centre(side, inner)
                .is_some_and(|c| c.contains(&(k / side)) && c.contains(&(k % side))),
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
    /// cell, an unfiltered snapshot cell or a fish-eye's sharp centre. Disk paint and
    /// filtered values are not.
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
                self.exact[i] = kind.is_exact(snapshot.side, k);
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
    fn exact_cells_follow_the_filter() {
        assert_eq!(Measurement::of_filter("nonoise", 5), Measurement::Exact);
        assert_eq!(Measurement::of_filter("mean", 5), Measurement::Filtered);
        let fisheye = Measurement::of_filter("fisheye", 3);
        assert_eq!(fisheye, Measurement::SharpCentre { inner: 3 });
        // A 9-wide snapshot, sharp centre 3×3: rows and columns 3..6.
        let exact: Vec<usize> = (0..81).filter(|&k| fisheye.is_exact(9, k)).collect();
        assert_eq!(exact, [30, 31, 32, 39, 40, 41, 48, 49, 50]);
        let all_blurred = Measurement::of_filter("fisheye", 8);
        assert!((0..81).all(|k| !all_blurred.is_exact(9, k)));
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
