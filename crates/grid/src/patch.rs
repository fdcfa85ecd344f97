//! Square blocks of values centred on a cell: raw drone captures and filtered snapshots.
use std::ops::Range;

use crate::{Cell, GridMap, Square};

/// The rows (and, alike, the columns) of a `side`-wide square that a fish-eye camera of sharp
/// side `inner` leaves untouched: the centre `inner × inner` block, with an even `inner`
/// bumped to odd so it stays centred. `None` when no ring would be left to blur (`inner`
/// after the bump `≥ side − 1`): such a camera blurs the whole square.
///
/// The drone's filter and the estimator both read the geometry here, so the cells the one
/// keeps exact are the cells the other trusts.
pub fn fisheye_sharp_centre(side: usize, inner: usize) -> Option<Range<usize>> {
    let inner = if inner % 2 == 0 { inner + 1 } else { inner };
    if inner + 1 >= side {
        return None;
    }
    let b = (side - inner) / 2;
    Some(b..b + inner)
}

/// A `side × side` block of values around `centre`, row-major. Cells off the grid or on land
/// hold 0 and are flagged invalid, so a filter can average them as zeros (as the camera sees
/// dark land) while consumers write only valid cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// The centre cell.
    pub centre: Cell,
    /// Side length (odd).
    pub side: usize,
    /// Values, row-major, `side * side` of them.
    pub values: Vec<f32>,
    /// Whether each cell is an in-grid water cell.
    pub valid: Vec<bool>,
}

impl Patch {
    /// Reads the square around `centre` from a row-major field over `map`.
    pub fn read(map: &GridMap, field: &[f32], square: Square, centre: Cell) -> Patch {
        let n = square.side() * square.side();
        let mut values = Vec::with_capacity(n);
        let mut valid = Vec::with_capacity(n);
        let water = map.water_mask();
        for cell in square.cells(centre) {
            match map.index(cell).filter(|&i| water[i]) {
                Some(i) => {
                    values.push(field[i]);
                    valid.push(true);
                }
                None => {
                    values.push(0.0);
                    valid.push(false);
                }
            }
        }
        Patch {
            centre,
            side: square.side(),
            values,
            valid,
        }
    }

    /// The cell at position `k` of the row-major block.
    pub fn cell(&self, k: usize) -> Cell {
        let h = (self.side / 2) as i32;
        Cell::new(
            self.centre.row - h + (k / self.side) as i32,
            self.centre.col - h + (k % self.side) as i32,
        )
    }

    /// `(cell, value)` of every valid position.
    pub fn valid_cells(&self) -> impl Iterator<Item = (Cell, f32)> + '_ {
        (0..self.values.len())
            .filter(|&k| self.valid[k])
            .map(|k| (self.cell(k), self.values[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fisheye_centre_is_centred_and_odd() {
        assert_eq!(fisheye_sharp_centre(9, 5), Some(2..7));
        assert_eq!(
            fisheye_sharp_centre(9, 4),
            Some(2..7),
            "even sides are bumped"
        );
        assert_eq!(fisheye_sharp_centre(9, 1), Some(4..5));
        assert_eq!(fisheye_sharp_centre(9, 7), Some(1..8), "a one-cell ring");
        assert_eq!(
            fisheye_sharp_centre(9, 8),
            None,
            "bumped to 9: no ring left"
        );
        assert_eq!(fisheye_sharp_centre(9, 9), None);
    }

    #[test]
    fn reads_zero_and_invalid_off_the_grid() {
        let map = GridMap::from_text("1 1 0\n1 1 1\n1 1 1\n").expect("valid");
        let field: Vec<f32> = (0..9).map(|v| v as f32).collect();
        let p = Patch::read(&map, &field, Square::new(3).expect("odd"), Cell::new(0, 0));
        assert_eq!(p.values, vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 3.0, 4.0]);
        assert_eq!(p.valid.iter().filter(|&&v| v).count(), 4);
        assert_eq!(p.cell(8), Cell::new(1, 1));
        let p = Patch::read(&map, &field, Square::new(3).expect("odd"), Cell::new(1, 1));
        assert!(!p.valid[2], "land cell (0, 2) is invalid");
        assert_eq!(p.values[2], 0.0);
    }
}

/// One water measurement: the value read at a cell.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Where it was taken.
    pub cell: Cell,
    /// The measured value, normalised to [0, 1].
    pub value: f32,
}
