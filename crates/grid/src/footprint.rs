//! Sensing footprints: the ASV influence disk and the drone camera square.
//!
//! Both are precomputed offset lists, applied to a centre cell and clipped to the grid (and,
//! where the caller asks, to water) on use, so the hot loops of the simulator never test
//! distances.
use crate::{Cell, Error, GridMap};

/// The cells within Euclidean distance `radius` of a centre (radius 2 gives 13 cells).
#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    radius: f64,
    offsets: Vec<(i32, i32)>,
}

impl Disk {
    /// A disk of the given radius in cells. Fails on a negative or non-finite radius, or one
    /// over 64 cells.
    pub fn new(radius: f64) -> Result<Disk, Error> {
        if !radius.is_finite() || !(0.0..=64.0).contains(&radius) {
            return Err(Error::OutOfRange {
                name: "influence_radius",
                value: radius.to_string(),
                why: "must be a finite number of cells in [0, 64]",
            });
        }
        let r = radius.floor() as i32;
        let mut offsets = Vec::new();
        for dr in -r..=r {
            for dc in -r..=r {
                if f64::from(dr * dr + dc * dc) <= radius * radius + 1e-9 {
                    offsets.push((dr, dc));
                }
            }
        }
        Ok(Disk { radius, offsets })
    }

    /// The radius in cells.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Number of cells of an unclipped disk.
    pub fn len(&self) -> usize {
        self.offsets.len()
    }

    /// Always false: a disk holds at least its centre.
    pub fn is_empty(&self) -> bool {
        self.offsets.is_empty()
    }

    /// How many cells the disk moved by `(dr, dc)` holds that it did not hold before: what
    /// a move adds to the area its vehicle just sampled.
    pub fn gained_by_shift(&self, dr: i32, dc: i32) -> usize {
        self.offsets
            .iter()
            .filter(|&&(r, c)| {
                !self
                    .offsets
                    .contains(&(r.saturating_add(dr), c.saturating_add(dc)))
            })
            .count()
    }

    /// Row-major indices of the water cells of the disk around `centre`.
    pub fn water_indices<'a>(
        &'a self,
        map: &'a GridMap,
        centre: Cell,
    ) -> impl Iterator<Item = usize> + 'a {
        let water = map.water_mask();
        self.offsets.iter().filter_map(move |&(dr, dc)| {
            map.index(Cell::new(centre.row + dr, centre.col + dc))
                .filter(|&i| water[i])
        })
    }

    /// The water cells of the disk around `centre`.
    pub fn water_cells<'a>(
        &'a self,
        map: &'a GridMap,
        centre: Cell,
    ) -> impl Iterator<Item = Cell> + 'a {
        self.offsets
            .iter()
            .map(move |&(dr, dc)| Cell::new(centre.row + dr, centre.col + dc))
            .filter(move |&c| map.is_water(c))
    }
}

/// An odd-sided square centred on a cell: the drone camera's field of view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Square {
    side: usize,
}

impl Square {
    /// A square of the given odd side. Fails on an even side, zero, or a side over 129.
    pub fn new(side: usize) -> Result<Square, Error> {
        if side == 0 || side % 2 == 0 || side > 129 {
            return Err(Error::OutOfRange {
                name: "influence_side",
                value: side.to_string(),
                why: "must be odd and in [1, 129]",
            });
        }
        Ok(Square { side })
    }

    /// Side length in cells.
    pub fn side(&self) -> usize {
        self.side
    }

    /// Cells from the centre to an edge: `(side - 1) / 2`.
    pub fn half(&self) -> i32 {
        (self.side / 2) as i32
    }

    /// Every cell of the square around `centre`, row-major, in or out of the grid.
    pub fn cells(&self, centre: Cell) -> impl Iterator<Item = Cell> {
        let h = self.half();
        (-h..=h)
            .flat_map(move |dr| (-h..=h).map(move |dc| Cell::new(centre.row + dr, centre.col + dc)))
    }

    /// Row-major grid indices of the in-grid cells of the square around `centre`.
    pub fn grid_indices<'a>(
        &'a self,
        map: &'a GridMap,
        centre: Cell,
    ) -> impl Iterator<Item = usize> + 'a {
        self.cells(centre).filter_map(move |c| map.index(c))
    }

    /// Row-major grid indices of the water cells of the square around `centre`.
    pub fn water_indices<'a>(
        &'a self,
        map: &'a GridMap,
        centre: Cell,
    ) -> impl Iterator<Item = usize> + 'a {
        let water = map.water_mask();
        self.grid_indices(map, centre).filter(move |&i| water[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_of_radius_two_has_thirteen_cells() {
        assert_eq!(Disk::new(2.0).expect("valid").len(), 13);
        assert_eq!(Disk::new(0.0).expect("valid").len(), 1);
        assert_eq!(Disk::new(1.0).expect("valid").len(), 5);
        assert_eq!(Disk::new(1.5).expect("valid").len(), 9);
        assert!(Disk::new(-1.0).is_err());
        assert!(Disk::new(f64::NAN).is_err());
    }

    #[test]
    fn disk_is_clipped_to_water() {
        let map = GridMap::from_text("1 1 1\n1 1 0\n1 0 0\n").expect("valid");
        let d = Disk::new(2.0).expect("valid");
        let mut cells: Vec<Cell> = d.water_cells(&map, Cell::new(0, 0)).collect();
        cells.sort();
        assert_eq!(
            cells,
            vec![
                Cell::new(0, 0),
                Cell::new(0, 1),
                Cell::new(0, 2),
                Cell::new(1, 0),
                Cell::new(1, 1),
                Cell::new(2, 0)
            ]
        );
    }

    #[test]
    fn square_rejects_even_sides_and_clips_to_grid() {
        assert!(Square::new(8).is_err());
        assert!(Square::new(0).is_err());
        let s = Square::new(9).expect("valid");
        assert_eq!(s.half(), 4);
        let map = GridMap::from_text(&"1 1 1 1 1 1\n".repeat(6)).expect("valid");
        // Centre in the corner: rows 0..=4 and cols 0..=4 are in the grid.
        assert_eq!(s.grid_indices(&map, Cell::new(0, 0)).count(), 25);
        assert_eq!(s.cells(Cell::new(0, 0)).count(), 81);
    }
}
