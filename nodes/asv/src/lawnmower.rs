//! The lawnmower ASV planner: a back-and-forth sweep along the map's rows.
//!
//! A vehicle runs along its lane (east or west) until the next cell is land or another ASV,
//! then turns round and shifts `lane` cells across (south or north) to the next lane. When
//! the shift meets the shore the lake ends that way: the cross direction flips and the sweep
//! comes back over the lanes it has not seen lately. A vehicle boxed in on both lane ends and
//! both shift directions (a bay, a channel) takes the first clear heading, so it never freezes
//! while it can move.
//!
//! In a fleet each vehicle sweeps a band of rows of its own ([`Lawnmower::band_of`]: the
//! lake's water split into equal shares from north to south), so the vehicles do not sweep
//! over each other's lanes; a vehicle outside its band first heads for it.
//!
//! The planner is unguided and deterministic: the sweep a vehicle starts on depends only on
//! its index and the map.
use hetpatrol_grid::{Cell, GridMap, Heading};

/// East (+column).
const EAST: Heading = Heading::ALL[2];
/// West (−column).
const WEST: Heading = Heading::ALL[6];
/// South (+row).
const SOUTH: Heading = Heading::ALL[0];
/// North (−row).
const NORTH: Heading = Heading::ALL[4];

/// The back-and-forth sweep.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lawnmower {
    lane: u32,
    start: (Heading, Heading),
    sweep: Heading,
    cross: Heading,
    /// Cells still to shift across before the next lane starts.
    shift_left: u32,
    /// The rows swept, inclusive (`None`: the whole map).
    band: Option<(i32, i32)>,
}

impl Lawnmower {
    /// A sweep with lanes `lane` cells apart (at least 1), starting east then south.
    pub fn new(lane: u32) -> Lawnmower {
        Lawnmower::starting(lane, EAST, SOUTH)
    }

    /// The sweep of vehicle `index`: east/south, west/north, east/north, west/south, …
    pub fn for_vehicle(lane: u32, index: u32) -> Lawnmower {
        let sweep = if index % 2 == 0 { EAST } else { WEST };
        let cross = if index % 4 == 0 || index % 4 == 3 {
            SOUTH
        } else {
            NORTH
        };
        Lawnmower::starting(lane, sweep, cross)
    }

    fn starting(lane: u32, sweep: Heading, cross: Heading) -> Lawnmower {
        Lawnmower {
            lane: lane.max(1),
            start: (sweep, cross),
            sweep,
            cross,
            shift_left: 0,
            band: None,
        }
    }

    /// Sweeps only rows `rows.0..=rows.1`.
    pub fn within(mut self, rows: (i32, i32)) -> Lawnmower {
        self.band = Some((rows.0.min(rows.1), rows.0.max(rows.1)));
        self
    }

    /// The band of vehicle `index` of `fleet` on `map`: the rows holding its `1/fleet` share
    /// of the water cells, counted from the north.
    pub fn band_of(map: &GridMap, index: u32, fleet: u32) -> (i32, i32) {
        let fleet = fleet.max(1);
        let index = index.min(fleet - 1);
        let total = map.water_count();
        let (first, last) = (u64::from(index), u64::from(index) + 1);
        let share = |k: u64| (k * total as u64 / u64::from(fleet)) as usize;
        let (lo, hi) = (share(first), share(last));
        let mut seen = 0usize;
        let mut band = (i32::MAX, i32::MIN);
        for r in 0..map.rows() as i32 {
            let in_row = (0..map.cols() as i32)
                .filter(|&c| map.is_water(Cell::new(r, c)))
                .count();
            // A row belongs to the band holding its first water cell.
            if in_row > 0 && seen >= lo && seen < hi.max(lo + 1) {
                band = (band.0.min(r), band.1.max(r));
            }
            seen += in_row;
        }
        if band.0 > band.1 {
            // Fewer water rows than vehicles: the whole map.
            (0, map.rows() as i32 - 1)
        } else {
            band
        }
    }

    /// Back to the start of the sweep, for a new episode.
    pub fn reset(&mut self) {
        (self.sweep, self.cross) = self.start;
        self.shift_left = 0;
    }

    /// Lane spacing in cells.
    pub fn lane(&self) -> u32 {
        self.lane
    }

    /// Whether the next cell along `h` is water and free of the other ASVs.
    fn clear(map: &GridMap, from: Cell, h: Heading, others: &[Cell]) -> bool {
        let c = from.offset(h, 1);
        map.is_water(c) && !others.contains(&c)
    }

    /// Whether a shift across from `cell` stays in water, clear of the others, and in the
    /// band.
    fn shift_clear(&self, map: &GridMap, cell: Cell, others: &[Cell]) -> bool {
        let next = cell.offset(self.cross, 1);
        Self::clear(map, cell, self.cross, others)
            && self
                .band
                .is_none_or(|(r0, r1)| (r0..=r1).contains(&next.row))
    }

    /// A heading towards the band (south when `south`), straight first, then diagonal,
    /// then any clear one.
    fn towards_band(
        &mut self,
        map: &GridMap,
        cell: Cell,
        others: &[Cell],
        south: bool,
    ) -> Option<Heading> {
        self.cross = if south { SOUTH } else { NORTH };
        self.shift_left = 0;
        let (straight, a, b) = if south {
            (SOUTH, Heading::ALL[1], Heading::ALL[7])
        } else {
            (NORTH, Heading::ALL[3], Heading::ALL[5])
        };
        [straight, a, b, self.sweep, self.sweep.reverse()]
            .into_iter()
            .chain(Heading::ALL)
            .find(|&h| Self::clear(map, cell, h, others))
    }

    /// The next heading from `cell` for a move of `length` mini-moves, or `None` when no
    /// neighbour is free water (hold).
    pub fn plan(
        &mut self,
        map: &GridMap,
        cell: Cell,
        others: &[Cell],
        length: u32,
    ) -> Option<Heading> {
        let length = length.max(1);
        if let Some((r0, r1)) = self.band {
            if cell.row < r0 || cell.row > r1 {
                return self.towards_band(map, cell, others, cell.row < r0);
            }
        }
        if self.shift_left > 0 {
            if self.shift_clear(map, cell, others) {
                self.shift_left = self.shift_left.saturating_sub(length);
                return Some(self.cross);
            }
            // The shore ends the shift early: the lake ends this way, come back over it.
            self.cross = self.cross.reverse();
            self.shift_left = 0;
        }
        if Self::clear(map, cell, self.sweep, others) {
            return Some(self.sweep);
        }
        // The lane ends: turn round and shift to the next lane, or the other way when the
        // lake ends on this side.
        self.sweep = self.sweep.reverse();
        for _ in 0..2 {
            if self.shift_clear(map, cell, others) {
                self.shift_left = self.lane.saturating_sub(length);
                return Some(self.cross);
            }
            self.cross = self.cross.reverse();
        }
        if Self::clear(map, cell, self.sweep, others) {
            return Some(self.sweep);
        }
        Heading::ALL
            .into_iter()
            .find(|&h| Self::clear(map, cell, h, others))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::goal_along;
    use proptest::prelude::*;

    fn open(rows: usize, cols: usize) -> GridMap {
        let row = vec!["1"; cols].join(" ");
        GridMap::from_text(&format!("{row}\n").repeat(rows)).unwrap()
    }

    /// Runs `moves` moves of `length` mini-moves from `start`, returning every cell passed.
    fn run(map: &GridMap, p: &mut Lawnmower, start: Cell, moves: usize, length: u32) -> Vec<Cell> {
        let mut at = start;
        let mut path = vec![at];
        for _ in 0..moves {
            let h = p.plan(map, at, &[], length);
            let goal = goal_along(map, at, h, length);
            let Some(h) = h else { break };
            while at != goal {
                at = at.offset(h, 1);
                path.push(at);
            }
        }
        path
    }

    #[test]
    fn sweeps_a_rectangle_lane_by_lane() {
        // 7 rows × 6 columns, lanes 3 apart, moves of 1 mini-move, from the north-west
        // corner. By hand: east along row 0 to column 5, 3 cells south, west along row 3 to
        // column 0, 3 south, east along row 6; then the shift south meets the shore and the
        // sweep comes back north (row 3).
        let map = open(7, 6);
        let mut p = Lawnmower::new(3);
        let path = run(&map, &mut p, Cell::new(0, 0), 5 + 3 + 5 + 3 + 5 + 3, 1);
        let mut expected = Vec::new();
        expected.extend((0..6).map(|c| Cell::new(0, c)));
        expected.extend((1..4).map(|r| Cell::new(r, 5)));
        expected.extend((0..5).rev().map(|c| Cell::new(3, c)));
        expected.extend((4..7).map(|r| Cell::new(r, 0)));
        expected.extend((1..6).map(|c| Cell::new(6, c)));
        expected.extend((3..6).rev().map(|r| Cell::new(r, 5)));
        assert_eq!(path, expected);
    }

    #[test]
    fn covers_every_lane_of_an_open_lake() {
        // Lanes 2 apart with a radius-1 disk (3 rows wide) tile the lake: every cell of a
        // 12×15 rectangle is within one row of a lane after one full sweep.
        let map = open(12, 15);
        let mut p = Lawnmower::new(2);
        let path = run(&map, &mut p, Cell::new(0, 0), 200, 2);
        let mut seen = vec![false; map.rows() * map.cols()];
        let disk = hetpatrol_grid::Disk::new(1.0).unwrap();
        for &c in &path {
            for i in disk.water_indices(&map, c) {
                seen[i] = true;
            }
        }
        assert_eq!(seen.iter().filter(|&&s| s).count(), map.water_count());
    }

    #[test]
    fn goes_round_an_island_and_other_vehicles() {
        // A square lake with a 3×3 island in the middle: the sweep reaches both sides.
        let mut text = String::new();
        for r in 0..11 {
            let row: Vec<&str> = (0..11)
                .map(|c| {
                    if (4..7).contains(&r) && (4..7).contains(&c) {
                        "0"
                    } else {
                        "1"
                    }
                })
                .collect();
            text.push_str(&row.join(" "));
            text.push('\n');
        }
        let map = GridMap::from_text(&text).unwrap();
        let mut p = Lawnmower::new(2);
        let path = run(&map, &mut p, Cell::new(0, 0), 300, 2);
        assert!(path.iter().all(|&c| map.is_water(c)));
        let beside = |east: bool| {
            path.iter()
                .any(|c| (4..7).contains(&c.row) && if east { c.col > 6 } else { c.col < 4 })
        };
        assert!(beside(true) && beside(false));
        // Another ASV right ahead: the sweep turns instead of pushing into it.
        let mut p = Lawnmower::new(2);
        let h = p
            .plan(&map, Cell::new(0, 0), &[Cell::new(0, 1)], 2)
            .unwrap();
        assert_ne!(h, EAST);
        // Boxed in: hold.
        let lone = GridMap::from_text("0 0 0\n0 1 0\n0 0 0\n").unwrap();
        assert_eq!(p.plan(&lone, Cell::new(1, 1), &[], 2), None);
    }

    #[test]
    fn bands_share_the_water_from_north_to_south() {
        // 12 rows of 10 water cells: four vehicles get three rows each.
        let map = open(12, 10);
        let bands: Vec<_> = (0..4).map(|k| Lawnmower::band_of(&map, k, 4)).collect();
        assert_eq!(bands, vec![(0, 2), (3, 5), (6, 8), (9, 11)]);
        // A vehicle out of its band heads for it, then sweeps inside it only.
        let mut p = Lawnmower::for_vehicle(2, 0).within(bands[2]);
        let path = run(&map, &mut p, Cell::new(0, 0), 120, 2);
        let inside = path.iter().position(|c| c.row >= 6).unwrap();
        assert!(path[..inside].windows(2).all(|w| w[1].row > w[0].row));
        assert!(
            path[inside..].iter().all(|c| (6..=8).contains(&c.row)),
            "{path:?}"
        );
        assert!((0..10).all(|c| path.contains(&Cell::new(6, c)) && path.contains(&Cell::new(8, c))));
        // One vehicle: the whole lake.
        assert_eq!(Lawnmower::band_of(&map, 0, 1), (0, 11));
    }

    proptest! {
        #[test]
        fn never_heads_for_land_or_another_vehicle(
            index in 0u32..8, lane in 1u32..6, r in 0i32..10, c in 0i32..10,
            o in 0i32..100, moves in 1usize..60,
        ) {
            let map = open(10, 10);
            let other = Cell::new(o / 10, o % 10);
            let mut p = Lawnmower::for_vehicle(lane, index);
            let mut at = Cell::new(r, c);
            prop_assume!(at != other);
            for _ in 0..moves {
                let Some(h) = p.plan(&map, at, &[other], 2) else { break };
                let next = at.offset(h, 1);
                prop_assert!(map.is_water(next) && next != other);
                at = next;
            }
        }
    }
}
