//! Vehicle motion on the grid: ASV moves of one-cell mini-moves, and drone flights.
use hetpatrol_grid::{Cell, GridMap, Heading};

/// The result of one ASV move.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AsvMove {
    /// Cells entered, in order (at most `movement_length`).
    pub visited: Vec<Cell>,
    /// Where the ASV ended.
    pub end: Cell,
    /// Distance travelled: 1 per straight mini-move, √2 per diagonal one.
    pub distance: f64,
    /// Whether a mini-move was refused (land, off-map, or another ASV's cell).
    pub blocked: bool,
}

/// Moves an ASV from `from` towards `target` by at most `length` one-cell mini-moves into
/// `out`, each along the 8-connected heading towards the target ([`Heading::towards`]), so a
/// target along one heading is reached in a straight line. It stops at the target; a
/// mini-move into land, off the map, or into a cell for which `occupied` is true stops it at
/// its last cell (`blocked`): positions are always whole water cells.
pub fn move_towards(
    map: &GridMap,
    from: Cell,
    target: Cell,
    length: u32,
    occupied: impl Fn(Cell) -> bool,
    out: &mut AsvMove,
) {
    out.visited.clear();
    out.end = from;
    out.distance = 0.0;
    out.blocked = false;
    for _ in 0..length {
        let Some(heading) = Heading::towards(out.end, target) else {
            return;
        };
        let next = out.end.offset(heading, 1);
        if !map.is_water(next) || occupied(next) {
            out.blocked = true;
            return;
        }
        out.end = next;
        out.distance += heading.step_length();
        out.visited.push(next);
    }
}

/// Flight time of a drone over `distance` cells at `speed_ratio` cells per time unit.
pub fn flight_time(distance: f64, speed_ratio: f64) -> f64 {
    distance / speed_ratio
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> GridMap {
        GridMap::from_text("0 0 0 0 0\n0 1 1 1 0\n0 1 1 0 0\n0 1 1 1 0\n0 0 0 0 0\n")
            .expect("valid")
    }

    #[test]
    fn free_move_visits_two_cells() {
        let m = map();
        let mut mv = AsvMove::default();
        move_towards(&m, Cell::new(1, 1), Cell::new(1, 3), 2, |_| false, &mut mv);
        assert_eq!(mv.visited, vec![Cell::new(1, 2), Cell::new(1, 3)]);
        assert_eq!(mv.end, Cell::new(1, 3));
        assert!(!mv.blocked);
        assert!((mv.distance - 2.0).abs() < 1e-12);
    }

    #[test]
    fn blocked_move_stops_on_the_last_water_cell() {
        let m = map();
        let mut mv = AsvMove::default();
        // (2,1) → east (2,2) → (2,3) is land: stop at (2,2), one cell, no fraction.
        move_towards(&m, Cell::new(2, 1), Cell::new(2, 3), 2, |_| false, &mut mv);
        assert_eq!(mv.visited, vec![Cell::new(2, 2)]);
        assert_eq!(mv.end, Cell::new(2, 2));
        assert!(mv.blocked);
        // Diagonal (1,1) → south-east (2,2) → (3,3): √2 each.
        move_towards(&m, Cell::new(1, 1), Cell::new(3, 3), 2, |_| false, &mut mv);
        assert_eq!(mv.end, Cell::new(3, 3));
        assert!((mv.distance - 2.0 * std::f64::consts::SQRT_2).abs() < 1e-12);
        // Off the map from the first mini-move: stays put.
        move_towards(&m, Cell::new(1, 2), Cell::new(-1, 2), 2, |_| false, &mut mv);
        assert_eq!(
            (mv.end, mv.visited.len(), mv.blocked),
            (Cell::new(1, 2), 0, true)
        );
        // Another ASV's cell blocks like land.
        move_towards(
            &m,
            Cell::new(1, 1),
            Cell::new(1, 3),
            2,
            |c| c == Cell::new(1, 3),
            &mut mv,
        );
        assert_eq!(mv.end, Cell::new(1, 2));
    }

    #[test]
    fn a_far_or_bent_target_takes_movement_length_steps_towards_it() {
        let m = GridMap::from_text(&"1 1 1 1 1 1\n".repeat(6)).expect("valid");
        let mut mv = AsvMove::default();
        // (2, 1) away: a diagonal, then straight on.
        move_towards(&m, Cell::new(0, 0), Cell::new(2, 1), 2, |_| false, &mut mv);
        assert_eq!(mv.visited, vec![Cell::new(1, 1), Cell::new(2, 1)]);
        // Five cells away: two mini-moves, not blocked, not there yet.
        move_towards(&m, Cell::new(0, 0), Cell::new(0, 5), 2, |_| false, &mut mv);
        assert_eq!((mv.end, mv.blocked), (Cell::new(0, 2), false));
        // The own cell: no move.
        move_towards(&m, Cell::new(3, 3), Cell::new(3, 3), 2, |_| false, &mut mv);
        assert!(mv.visited.is_empty() && !mv.blocked);
    }
}
