//! What the learned planner sees of one state: two egocentric windows of the lake, and the
//! actions it may take there.
//!
//! The windows are centred on the deciding vehicle, so one network serves every vehicle and
//! every lake: a near window at one cell a pixel (the disk and the next moves) and a far one
//! at [`FAR`] cells a pixel (where the stale water lies). Each has [`LAYERS`] layers:
//!
//! | layer | near and far |
//! |---|---|
//! | water | 1 on water, 0 on land and off the map |
//! | idleness | `w_A`, 0 where an earlier vehicle of the consensus claimed the cell |
//! | importance | the estimate ω̂ on water |
//! | vehicles | 1 where another vehicle is or is going |
//! | track | this vehicle's last move ends, 1 now, fading over [`Tracks::LENGTH`] moves |
//!
//! A far pixel averages its cells (water, idleness, importance) or takes their maximum
//! (vehicles, track: one boat in four cells must not fade to a quarter).
use std::collections::BTreeMap;

use hetpatrol_grid::{Cell, Heading};
use hetpatrol_protocol::AgentId;

use crate::walk::move_end;
use crate::{Claimed, Scene};

/// Side of both windows, pixels.
pub const WINDOW: usize = 32;
/// Cells a far pixel spans along each axis.
pub const FAR: i32 = 2;
/// Layers of one window.
pub const LAYERS: usize = 5;
/// Input channels of the network: the near window's layers, then the far window's.
pub const CHANNELS: usize = 2 * LAYERS;
/// Actions: the eight headings, in [`Heading::ALL`] order.
pub const HEADINGS: usize = 8;

/// The last move ends of every ASV, newest last: the learned planner's "own track" layer,
/// and the heading its no-go-back mask forbids reversing.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Tracks(BTreeMap<AgentId, Vec<Cell>>);

impl Tracks {
    /// Move ends kept per vehicle.
    pub const LENGTH: usize = 8;

    /// `agent` is at `cell`; a cell it is already at is no new move end.
    pub fn saw(&mut self, agent: AgentId, cell: Cell) {
        let t = self.0.entry(agent).or_default();
        if t.last() != Some(&cell) {
            if t.len() == Self::LENGTH {
                t.remove(0);
            }
            t.push(cell);
        }
    }

    /// The track of the vehicle now at `cell`, oldest first (empty when none is there).
    pub fn at(&self, cell: Cell) -> &[Cell] {
        self.0
            .values()
            .find(|t| t.last() == Some(&cell))
            .map_or(&[], Vec::as_slice)
    }

    /// Every track, for a new episode.
    pub fn clear(&mut self) {
        self.0.clear();
    }
}

/// One observation, `CHANNELS × WINDOW × WINDOW`, channel-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation(pub Vec<f32>);

impl Observation {
    /// Values per observation.
    pub const LEN: usize = CHANNELS * WINDOW * WINDOW;

    /// A 64-bit FNV-1a hash of the values' bits: every node of the fleet computes the same
    /// observation of a state, so it keys a cache of network outputs, and seeds exploration
    /// that every node agrees on.
    pub fn fingerprint(&self) -> u64 {
        self.0.iter().fold(0xcbf2_9ce4_8422_2325, |h, v| {
            (h ^ u64::from(v.to_bits())).wrapping_mul(0x0100_0000_01b3)
        })
    }
}

/// The observation of the vehicle at `from`: `claimed` cells count as visited, `blocked`
/// cells (the other vehicles and their goals) as vehicles.
pub fn observe(scene: &Scene<'_>, from: Cell, claimed: &Claimed, blocked: &[Cell]) -> Observation {
    let map = scene.map;
    let track = scene.tracks.map_or(&[][..], |t| t.at(from));
    let weight_of_track = |c: Cell| -> f32 {
        if c == from {
            return 1.0;
        }
        // Newest first: the move before this one weighs 1 - 1/LENGTH, and so on.
        track
            .iter()
            .rev()
            .position(|&t| t == c)
            .map_or(0.0, |k| 1.0 - k as f32 / Tracks::LENGTH as f32)
    };
    let mut data = vec![0.0f32; Observation::LEN];
    let half = (WINDOW / 2) as i32;
    for (scale, span) in [1, FAR].into_iter().enumerate() {
        let base = scale * LAYERS * WINDOW * WINDOW;
        let cells = (span * span) as f32;
        for py in 0..WINDOW {
            for px in 0..WINDOW {
                let (mut water, mut idle, mut imp, mut veh, mut trk) = (0.0, 0.0, 0.0, 0.0, 0.0f32);
                let r0 = from.row + (py as i32 - half) * span;
                let c0 = from.col + (px as i32 - half) * span;
                for dr in 0..span {
                    for dc in 0..span {
                        let c = Cell::new(r0 + dr, c0 + dc);
                        let Some(i) = map.index(c).filter(|_| map.is_water(c)) else {
                            continue;
                        };
                        water += 1.0;
                        if claimed.at(i) == 0 {
                            idle += scene.idleness.get(i).copied().unwrap_or(0.0);
                        }
                        imp += scene.importance.get(i).copied().unwrap_or(0.0);
                        if blocked.contains(&c) {
                            veh = 1.0f32;
                        }
                        trk = trk.max(weight_of_track(c));
                    }
                }
                let p = py * WINDOW + px;
                let plane = WINDOW * WINDOW;
                data[base + p] = water / cells;
                data[base + plane + p] = idle / cells;
                data[base + 2 * plane + p] = imp / cells;
                data[base + 3 * plane + p] = veh;
                data[base + 4 * plane + p] = trk;
            }
        }
    }
    Observation(data)
}

/// The headings the vehicle at `from` may take, in [`Heading::ALL`] order.
///
/// * Safe: the first mini-move is water and no `blocked` cell, and the move does not end on
///   a `blocked` cell (as the guided planners' first move).
/// * No going back: not the reverse of the vehicle's last move (from its track), unless
///   nothing else is safe.
pub fn allowed(scene: &Scene<'_>, from: Cell, blocked: &[Cell]) -> [bool; HEADINGS] {
    let mut safe = [false; HEADINGS];
    for (k, h) in Heading::ALL.into_iter().enumerate() {
        safe[k] = move_end(scene.map, from, h, scene.movement_length, blocked)
            .is_some_and(|end| !blocked.contains(&end));
    }
    let track = scene.tracks.map_or(&[][..], |t| t.at(from));
    let back = match track {
        [.., before, now] if *now == from => {
            let (dr, dc) = (from.row - before.row, from.col - before.col);
            Heading::ALL
                .into_iter()
                .position(|h| h.delta() == (-dr.signum(), -dc.signum()))
        }
        _ => None,
    };
    let mut allowed = safe;
    if let Some(b) = back {
        allowed[b] = false;
        if !allowed.iter().any(|&a| a) {
            allowed[b] = safe[b];
        }
    }
    allowed
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::testing::{open, scene};
    use hetpatrol_grid::{Disk, GridMap};

    fn at(o: &Observation, scale: usize, layer: usize, py: usize, px: usize) -> f32 {
        o.0[((scale * LAYERS + layer) * WINDOW + py) * WINDOW + px]
    }

    #[test]
    fn the_windows_are_centred_on_the_vehicle() {
        // A 10×10 open lake; the vehicle at (2, 3). Near pixel (16, 16) is its cell, so the
        // lake's corner (0, 0) is pixel (14, 13) and (9, 9) is pixel (23, 22). Far pixel
        // (16, 16) spans cells (2..4, 3..5), all water; far pixel (15, 14) spans (0..2,
        // -1..1): two water cells of four.
        let map = open(10);
        let disk = Disk::new(1.0).unwrap();
        let importance: Vec<f32> = (0..100).map(|i| i as f32 / 100.0).collect();
        let idleness = vec![0.5f32; 100];
        let s = scene(&map, &importance, &idleness, &disk);
        let o = observe(&s, Cell::new(2, 3), &Claimed::new(100), &[Cell::new(9, 9)]);
        assert_eq!(o.0.len(), Observation::LEN);
        assert_eq!(at(&o, 0, 0, 14, 13), 1.0);
        assert_eq!(at(&o, 0, 0, 13, 13), 0.0, "off the map is not water");
        assert_eq!(at(&o, 0, 0, 23, 22), 1.0);
        assert_eq!(at(&o, 0, 0, 24, 22), 0.0);
        assert_eq!(at(&o, 0, 2, 16, 16), 0.23, "ω̂ of cell (2, 3)");
        assert_eq!(at(&o, 0, 3, 23, 22), 1.0, "the other vehicle");
        assert_eq!(at(&o, 0, 4, 16, 16), 1.0, "the vehicle itself");
        assert_eq!(at(&o, 1, 0, 16, 16), 1.0);
        assert_eq!(at(&o, 1, 0, 15, 14), 0.5);
        // ω̂ averaged over cells (0, 0), (1, 0): (0.00 + 0.10) / 4 per pixel of four.
        assert!((at(&o, 1, 2, 15, 14) - 0.025).abs() < 1e-6);
    }

    #[test]
    fn claimed_cells_read_as_visited_and_the_track_fades() {
        let map = open(10);
        let disk = Disk::new(0.0).unwrap();
        let (importance, idleness) = (vec![0.0f32; 100], vec![1.0f32; 100]);
        let mut tracks = Tracks::default();
        for c in [Cell::new(5, 1), Cell::new(5, 3), Cell::new(5, 5)] {
            tracks.saw(AgentId::asv(0), c);
        }
        let mut s = scene(&map, &importance, &idleness, &disk);
        s.tracks = Some(&tracks);
        let mut claimed = Claimed::new(100);
        claimed.add(
            &s,
            &crate::Plan {
                goal: Cell::new(5, 7),
                score: 0.0,
                ends: vec![Cell::new(5, 7)],
                decision: None,
            },
        );
        let o = observe(&s, Cell::new(5, 5), &claimed, &[]);
        assert_eq!(at(&o, 0, 1, 16, 18), 0.0, "claimed by an earlier vehicle");
        assert_eq!(at(&o, 0, 1, 16, 17), 1.0);
        assert_eq!(at(&o, 0, 4, 16, 16), 1.0);
        assert_eq!(at(&o, 0, 4, 16, 14), 1.0 - 1.0 / 8.0);
        assert_eq!(at(&o, 0, 4, 16, 12), 1.0 - 2.0 / 8.0);
    }

    #[test]
    fn masks_forbid_land_vehicles_and_going_back() {
        // A 1×9 channel; the vehicle at column 4 came from column 2 (east). West (action 6)
        // is the way back and is masked; only east (action 2) is left.
        let map = GridMap::from_text("1 1 1 1 1 1 1 1 1\n").unwrap();
        let disk = Disk::new(0.0).unwrap();
        let (importance, idleness) = ([0.0f32; 9], [1.0f32; 9]);
        let mut tracks = Tracks::default();
        tracks.saw(AgentId::asv(0), Cell::new(0, 2));
        tracks.saw(AgentId::asv(0), Cell::new(0, 4));
        let mut s = scene(&map, &importance, &idleness, &disk);
        s.tracks = Some(&tracks);
        let a = allowed(&s, Cell::new(0, 4), &[]);
        let names: Vec<u8> = (0..8u8).filter(|&k| a[usize::from(k)]).collect();
        let east = Heading::ALL
            .iter()
            .position(|h| h.delta() == (0, 1))
            .unwrap();
        assert_eq!(names, vec![east as u8]);
        // Another vehicle east at column 5: going back is all that is left.
        let a = allowed(&s, Cell::new(0, 4), &[Cell::new(0, 5)]);
        let west = Heading::ALL
            .iter()
            .position(|h| h.delta() == (0, -1))
            .unwrap();
        assert!(a[west] && a.iter().filter(|&&x| x).count() == 1);
    }

    #[test]
    fn tracks_keep_the_last_move_ends() {
        let mut t = Tracks::default();
        for k in 0..12 {
            t.saw(AgentId::asv(1), Cell::new(0, k));
            t.saw(AgentId::asv(1), Cell::new(0, k));
        }
        let track = t.at(Cell::new(0, 11));
        assert_eq!(track.len(), Tracks::LENGTH);
        assert_eq!(track[0], Cell::new(0, 4));
        assert!(t.at(Cell::new(0, 3)).is_empty());
    }
}
