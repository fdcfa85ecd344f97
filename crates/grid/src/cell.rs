//! Grid cells and the eight headings of an ASV.
use serde::{Deserialize, Serialize};

/// A grid position `(row, col)`. Signed so that off-map neighbours can be represented and
/// rejected instead of wrapping.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct Cell {
    /// Row, 0 at the top (north) of the grid.
    pub row: i32,
    /// Column, 0 at the left (west) of the grid.
    pub col: i32,
}

impl Cell {
    /// A cell from its row and column.
    pub const fn new(row: i32, col: i32) -> Self {
        Cell { row, col }
    }

    /// The cell one step along `heading`, scaled by `k`.
    pub const fn offset(self, heading: Heading, k: i32) -> Self {
        let (dr, dc) = heading.delta();
        Cell::new(self.row + dr * k, self.col + dc * k)
    }

    /// Euclidean distance in cells.
    pub fn distance(self, other: Cell) -> f64 {
        let dr = f64::from(self.row - other.row);
        let dc = f64::from(self.col - other.col);
        (dr * dr + dc * dc).sqrt()
    }

    /// Chebyshev distance: the fewest 8-connected mini-moves from `self` to `other`.
    pub fn chebyshev(self, other: Cell) -> u32 {
        (self.row - other.row)
            .unsigned_abs()
            .max((self.col - other.col).unsigned_abs())
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.row, self.col)
    }
}

/// One of the eight ASV actions: heading `a·45°`, with `(round cos, round sin)` added to
/// `(row, col)` as in the thesis (SYSTEM.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Heading(u8);

const DELTAS: [(i32, i32); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

impl Heading {
    /// All eight headings in action order 0..8.
    pub const ALL: [Heading; 8] = [
        Heading(0),
        Heading(1),
        Heading(2),
        Heading(3),
        Heading(4),
        Heading(5),
        Heading(6),
        Heading(7),
    ];

    /// The heading of action `a`, or `None` outside `0..8`.
    pub const fn from_action(a: u8) -> Option<Heading> {
        if a < 8 {
            Some(Heading(a))
        } else {
            None
        }
    }

    /// The action number `0..8`.
    pub const fn action(self) -> u8 {
        self.0
    }

    /// `(d_row, d_col)` of one mini-move.
    pub const fn delta(self) -> (i32, i32) {
        DELTAS[self.0 as usize]
    }

    /// The heading of the 8-connected mini-move from `from` towards `to` (each axis moves by
    /// the sign of its difference), or `None` when they are the same cell.
    pub fn towards(from: Cell, to: Cell) -> Option<Heading> {
        let d = ((to.row - from.row).signum(), (to.col - from.col).signum());
        DELTAS
            .iter()
            .position(|&x| x == d)
            .map(|a| Heading(a as u8))
    }

    /// The opposite heading, `(a + 4) mod 8`.
    pub const fn reverse(self) -> Heading {
        Heading((self.0 + 4) % 8)
    }

    /// Whether a mini-move along this heading is diagonal (length √2).
    pub const fn is_diagonal(self) -> bool {
        self.0 % 2 == 1
    }

    /// Length of one mini-move in cells: 1 or √2.
    pub fn step_length(self) -> f64 {
        if self.is_diagonal() {
            std::f64::consts::SQRT_2
        } else {
            1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deltas_are_rounded_cos_sin() {
        for h in Heading::ALL {
            let angle = f64::from(h.action()) * std::f64::consts::FRAC_PI_4;
            let (dr, dc) = h.delta();
            assert_eq!(dr, angle.cos().round() as i32);
            assert_eq!(dc, angle.sin().round() as i32);
            assert_eq!(h.reverse().reverse(), h);
            let (rr, rc) = h.reverse().delta();
            assert_eq!((rr, rc), (-dr, -dc));
        }
        assert_eq!(Heading::from_action(8), None);
    }

    #[test]
    fn towards_and_chebyshev() {
        let c = Cell::new(5, 5);
        for h in Heading::ALL {
            assert_eq!(Heading::towards(c, c.offset(h, 3)), Some(h));
        }
        assert_eq!(Heading::towards(c, c), None);
        // (2, 1) away: diagonal first.
        assert_eq!(
            Heading::towards(c, Cell::new(7, 6)),
            Heading::from_action(1)
        );
        assert_eq!(c.chebyshev(Cell::new(7, 6)), 2);
        assert_eq!(c.chebyshev(Cell::new(1, 9)), 4);
    }
}
