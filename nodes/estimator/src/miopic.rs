//! The miopic map and visited mask: what the fleet has measured, the estimator's two inputs,
//! and which cells hold an exact measurement (what a model's estimate must keep).
use hetpatrol_grid::NoiseFilter;
use hetpatrol_grid::{fisheye_sharp_centre, Disk, GridMap, Square, VisitedMask};
use hetpatrol_protocol::{SampleReport, SnapshotReport, Stamp};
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
    /// The measurement kind of a camera filter.
    pub fn of_filter(filter: NoiseFilter) -> Measurement {
        match filter {
            NoiseFilter::NoNoise => Measurement::Exact,
            NoiseFilter::FishEye { inner } => Measurement::SharpCentre { inner },
            NoiseFilter::Mean => Measurement::Filtered,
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

/// The order of writes into one cell: a later key wins, whatever order messages arrive in.
///
/// `(stamp, rank, agent index, sequence)`: newer measurements win; within one stamp, an ASV's
/// disk paint (rank 0) loses to exact sample cells (rank 1), which lose to drone snapshots
/// (rank 2); ties go to the higher agent index, then the later sample. Ingesting one event's
/// messages in the headless order (ASVs by id, each in sampling order, then drones by id)
/// writes in increasing key order, so the last-writer-wins map equals in-order ingestion, and
/// any other delivery order gives the same map.
type WriteKey = (i64, u8, u32, u32);

const NEVER: WriteKey = (i64::MIN, 0, 0, 0);
const RANK_DISK: u8 = 0;
const RANK_SAMPLE: u8 = 1;
const RANK_SNAPSHOT: u8 = 2;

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
    /// The key of the write each cell holds.
    keys: Vec<WriteKey>,
    /// The newest stamp of any report taken in (nanoseconds), the reference of
    /// [`Observations::freshness`]; `i64::MIN` before the first.
    newest: i64,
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
        let n = map.rows() * map.cols();
        Observations {
            map_shape: map.shape(),
            miopic: vec![0.0; n],
            exact: vec![false; n],
            keys: vec![NEVER; n],
            newest: i64::MIN,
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
        self.keys.fill(NEVER);
        self.newest = i64::MIN;
        self.visited.clear();
    }

    fn write(&mut self, i: usize, key: WriteKey, value: f32, exact: bool) {
        if key >= self.keys[i] {
            self.keys[i] = key;
            self.miopic[i] = value;
            self.exact[i] = exact;
        }
    }

    /// Writes one ASV sample: its cell (and, in mode `miopic`, the disk around it).
    pub fn ingest_sample(&mut self, map: &GridMap, report: &SampleReport) {
        let SampleReport {
            agent,
            stamp,
            sequence,
            sample,
        } = *report;
        let (t, a) = (stamp.nanos(), agent.index);
        self.newest = self.newest.max(t);
        if self.mode == MiopicMode::Miopic {
            let key = (t, RANK_DISK, a, sequence);
            for i in self.disk.water_indices(map, sample.cell) {
                if key >= self.keys[i] {
                    self.keys[i] = key;
                    self.miopic[i] = sample.value;
                    self.exact[i] = false;
                }
            }
        }
        if let Some(i) = map.index(sample.cell) {
            self.write(i, (t, RANK_SAMPLE, a, sequence), sample.value, true);
        }
        self.visited.mark_sample(map, sample.cell);
    }

    /// Writes a drone snapshot: every in-grid cell of its square, whoever measured it before.
    /// `kind` says which of its values are exact: the fleet's camera decides it, never the
    /// sender.
    pub fn ingest_snapshot(&mut self, map: &GridMap, report: &SnapshotReport, kind: Measurement) {
        let p = &report.patch;
        let key = (
            report.stamp.nanos(),
            RANK_SNAPSHOT,
            report.agent.index,
            report.sequence,
        );
        self.newest = self.newest.max(key.0);
        for k in 0..p.values.len() {
            if let Some(i) = map.index(p.cell(k)) {
                self.write(i, key, p.values[k], kind.is_exact(p.side, k));
            }
        }
        self.visited.mark_snapshot(map, p.centre);
    }

    /// These observations as the thesis's NPY frames hold them: every miopic value cut to
    /// `⌊255·x⌋ / 255` (the visited mask, 0 or 1, is unchanged). The thesis trained and
    /// scored its networks on such frames, so its protocol feeds them.
    pub fn quantized(&self) -> Observations {
        let mut q = self.clone();
        for v in &mut q.miopic {
            *v = hetpatrol_grid::uint8::round_trip(*v);
        }
        q
    }

    /// How recent each cell's last value is, row-major: `exp(−age / time_s)`, where `age` is
    /// the seconds from the cell's measurement to the newest stamp taken in, and 0 for a
    /// cell never measured. 1 is "measured at the newest stamp".
    ///
    /// The reference is the newest data, not a clock: an estimate stays a pure function of
    /// the reports it was given, so the headless bus, the DDS node and a replay agree, and a
    /// real vehicle's stamps need no clock shared with the estimator.
    pub fn freshness(&self, time_s: f64, out: &mut Vec<f32>) {
        out.clear();
        let newest = self.newest;
        out.extend(self.keys.iter().map(|k| {
            if k.0 == i64::MIN {
                0.0
            } else {
                // i128: stamps span the whole i64 range, so the difference may not fit i64.
                let age_s = (i128::from(newest) - i128::from(k.0)) as f64 * 1e-9;
                (-age_s.max(0.0) / time_s).exp() as f32
            }
        }));
    }

    /// The newest stamp taken in, if any.
    pub fn newest(&self) -> Option<Stamp> {
        (self.newest != i64::MIN).then(|| Stamp::from_nanos(self.newest))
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
    use hetpatrol_grid::{Cell, NoiseKind, Patch, Sample};
    use hetpatrol_protocol::AgentId;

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

    fn sample(asv: u32, seq: u32, t: i64, cell: Cell, value: f32) -> SampleReport {
        SampleReport {
            agent: AgentId::asv(asv),
            stamp: Stamp::from_nanos(t),
            sequence: seq,
            sample: Sample { cell, value },
        }
    }

    fn snapshot(drone: u32, t: i64, centre: Cell, value: f32) -> SnapshotReport {
        SnapshotReport {
            agent: AgentId::drone(drone),
            stamp: Stamp::from_nanos(t),
            sequence: 0,
            filter: NoiseKind::NoNoise,
            patch: Patch {
                centre,
                side: 3,
                values: vec![value; 9],
                valid: vec![true; 9],
            },
        }
    }

    #[test]
    fn exact_cells_follow_the_filter() {
        assert_eq!(
            Measurement::of_filter(NoiseFilter::NoNoise),
            Measurement::Exact
        );
        assert_eq!(
            Measurement::of_filter(NoiseFilter::Mean),
            Measurement::Filtered
        );
        let fisheye = Measurement::of_filter(NoiseFilter::FishEye { inner: 3 });
        assert_eq!(fisheye, Measurement::SharpCentre { inner: 3 });
        // A 9-wide snapshot, sharp centre 3×3: rows and columns 3..6.
        let exact: Vec<usize> = (0..81).filter(|&k| fisheye.is_exact(9, k)).collect();
        assert_eq!(exact, [30, 31, 32, 39, 40, 41, 48, 49, 50]);
        let all_blurred = Measurement::SharpCentre { inner: 8 };
        assert!((0..81).all(|k| !all_blurred.is_exact(9, k)));
    }

    #[test]
    fn freshness_counts_from_the_newest_report() {
        let (map, mut o) = obs(MiopicMode::None, false);
        let mut f = Vec::new();
        o.freshness(100.0, &mut f);
        assert!(f.iter().all(|&v| v == 0.0), "nothing measured yet");
        assert_eq!(o.newest(), None);
        let s = 1_000_000_000;
        o.ingest_sample(&map, &sample(0, 0, 50 * s, Cell::new(0, 0), 0.5));
        o.ingest_sample(&map, &sample(1, 0, 250 * s, Cell::new(3, 4), 0.5));
        // A late report of an older measurement moves neither the reference nor a newer cell.
        o.ingest_sample(&map, &sample(0, 1, 150 * s, Cell::new(3, 4), 0.2));
        o.freshness(100.0, &mut f);
        assert_eq!(o.newest(), Some(Stamp::from_nanos(250 * s)));
        // 200 s old at τ = 100 s: e^-2; measured at the reference: 1.
        assert!((f[0] - (-2.0f32).exp()).abs() < 1e-6, "{}", f[0]);
        assert_eq!(f[3 * 5 + 4], 1.0);
        assert_eq!(f.iter().filter(|&&v| v > 0.0).count(), 2);
        // A snapshot at 300 s refreshes its 3×3 square and ages everything else by 50 s.
        o.ingest_snapshot(
            &map,
            &snapshot(0, 300 * s, Cell::new(1, 1), 0.4),
            Measurement::Exact,
        );
        o.freshness(100.0, &mut f);
        assert_eq!(f[0], 1.0);
        assert!((f[3 * 5 + 4] - (-0.5f32).exp()).abs() < 1e-6);
        o.reset();
        o.freshness(100.0, &mut f);
        assert!(f.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn quantized_floors_values_and_keeps_the_rest() {
        let (map, mut o) = obs(MiopicMode::Miopic, false);
        o.ingest_sample(&map, &sample(0, 0, 1, Cell::new(1, 1), 0.5));
        o.ingest_sample(&map, &sample(1, 0, 1, Cell::new(3, 4), 1.0));
        let q = o.quantized();
        // 255·0.5 = 127.5 → 127; 1.0 stays 1.0; unpainted cells stay 0.
        assert_eq!(q.miopic()[5 + 1], 127.0 / 255.0);
        assert_eq!(q.miopic()[3 * 5 + 4], 1.0);
        assert_eq!(q.miopic()[4], 0.0);
        assert_eq!(q.exact(), o.exact());
        assert_eq!(q.visited().count(), o.visited().count());
    }

    #[test]
    fn mode_none_writes_only_sample_cells() {
        let (map, mut o) = obs(MiopicMode::None, false);
        o.ingest_sample(&map, &sample(0, 0, 1, Cell::new(1, 1), 0.5));
        assert_eq!(o.miopic().iter().filter(|&&v| v > 0.0).count(), 1);
        assert_eq!(o.visited().count(), 1);
    }

    #[test]
    fn mode_miopic_paints_disks_then_exact_cells() {
        let (map, mut o) = obs(MiopicMode::Miopic, false);
        o.ingest_sample(&map, &sample(0, 0, 1, Cell::new(1, 1), 0.2));
        o.ingest_sample(&map, &sample(0, 1, 1, Cell::new(1, 2), 0.8));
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
    fn any_arrival_order_gives_the_in_order_map() {
        // One event (stamp 5): two ASVs' samples in disk mode, then two overlapping
        // snapshots; then a later event (stamp 9) touching the same cells.
        let msgs_t5 = [
            Either::S(sample(0, 0, 5, Cell::new(1, 1), 0.1)),
            Either::S(sample(0, 1, 5, Cell::new(1, 2), 0.2)),
            Either::S(sample(1, 0, 5, Cell::new(0, 2), 0.3)),
            Either::P(snapshot(0, 5, Cell::new(3, 3), 0.4)),
            Either::P(snapshot(1, 5, Cell::new(2, 3), 0.5)),
        ];
        let msgs_t9 = [
            Either::S(sample(1, 1, 9, Cell::new(2, 3), 0.6)),
            Either::P(snapshot(0, 9, Cell::new(0, 0), 0.7)),
        ];
        let all: Vec<&Either> = msgs_t5.iter().chain(&msgs_t9).collect();
        let (map, mut in_order) = obs(MiopicMode::Miopic, true);
        for m in &all {
            m.ingest(&map, &mut in_order);
        }
        // Every permutation of 7 messages is 5040; take them all.
        let mut idx: Vec<usize> = (0..all.len()).collect();
        let mut count = 0;
        permute(&mut idx, 0, &mut |order| {
            let (map, mut o) = obs(MiopicMode::Miopic, true);
            for &k in order {
                all[k].ingest(&map, &mut o);
            }
            assert_eq!(o.miopic(), in_order.miopic(), "order {order:?}");
            assert_eq!(o.exact(), in_order.exact(), "order {order:?}");
            assert_eq!(o.visited(), in_order.visited());
            count += 1;
        });
        assert_eq!(count, 5040);
        // And the in-order map is what the rules say: the later snapshot of drone 1 at (2,3)
        // covers (1,2): 0.5, then the stamp-9 sample at (2,3) overwrites its own cell.
        assert_eq!(in_order.miopic()[5 + 2], 0.5);
        assert_eq!(in_order.miopic()[2 * 5 + 3], 0.6);
        assert!(in_order.exact()[2 * 5 + 3]);
        assert_eq!(in_order.miopic()[0], 0.7, "the stamp-9 snapshot");
    }

    enum Either {
        S(SampleReport),
        P(SnapshotReport),
    }

    impl Either {
        fn ingest(&self, map: &GridMap, o: &mut Observations) {
            match self {
                Either::S(s) => o.ingest_sample(map, s),
                Either::P(p) => o.ingest_snapshot(map, p, Measurement::Exact),
            }
        }
    }

    fn permute(v: &mut Vec<usize>, k: usize, f: &mut dyn FnMut(&[usize])) {
        if k == v.len() {
            f(v);
            return;
        }
        for i in k..v.len() {
            v.swap(k, i);
            permute(v, k + 1, f);
            v.swap(k, i);
        }
    }

    #[test]
    fn snapshots_overwrite_and_mark_visited() {
        let (map, mut o) = obs(MiopicMode::None, true);
        o.ingest_sample(&map, &sample(0, 0, 1, Cell::new(1, 1), 0.5));
        assert!(o.exact()[5 + 1], "an ASV sample is exact");
        let mut p = snapshot(0, 1, Cell::new(1, 1), 0.25);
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
        p = snapshot(0, 2, Cell::new(3, 4), 0.75);
        o.ingest_snapshot(&map, &p, Measurement::Exact);
        assert_eq!(o.miopic()[3 * 5 + 4], 0.75);
        let exact: Vec<usize> = (0..20).filter(|&i| o.exact()[i]).collect();
        assert_eq!(
            exact,
            [13, 14, 18, 19],
            "the in-grid cells of the corner square"
        );
        // An older message arriving late does not overwrite a newer one.
        o.ingest_sample(&map, &sample(0, 1, 0, Cell::new(3, 4), 0.9));
        assert_eq!(o.miopic()[3 * 5 + 4], 0.75);
        let (map, mut o) = obs(MiopicMode::None, false);
        o.ingest_snapshot(&map, &p, Measurement::Exact);
        assert_eq!(o.visited().count(), 1, "centre only");
        o.reset();
        assert!(!o.exact().iter().any(|&e| e), "reset forgets exactness");
    }
}
