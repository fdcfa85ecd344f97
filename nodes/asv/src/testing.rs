//! Fixtures shared by the planners' tests.
use hetpatrol_grid::{Cell, Disk, GridMap};

use crate::Scene;

/// An `n`×`n` lake of open water.
pub(crate) fn open(n: usize) -> GridMap {
    let row = vec!["1"; n].join(" ");
    GridMap::from_text(&format!("{row}\n").repeat(n)).expect("a valid grid")
}

/// A scene with τ = 0.01, λ = 1 and moves of two mini-moves.
pub(crate) fn scene<'a>(
    map: &'a GridMap,
    importance: &'a [f32],
    idleness: &'a [f32],
    disk: &'a Disk,
) -> Scene<'a> {
    Scene {
        map,
        importance,
        idleness,
        disk,
        tau: 0.01,
        lambda: 1.0,
        movement_length: 2,
        tracks: None,
    }
}

/// The 1×7 channel of greedy's hand-computed eq. 4 case: a radius-1 disk, idleness 0.5
/// everywhere and ω̂ = [0, 0.2, 0.4, 0.6, 0, 0, 0].
pub(crate) fn channel() -> (GridMap, Disk, [f32; 7], [f32; 7]) {
    (
        GridMap::from_text("1 1 1 1 1 1 1\n").expect("a valid grid"),
        Disk::new(1.0).expect("a valid radius"),
        [0.0, 0.2, 0.4, 0.6, 0.0, 0.0, 0.0],
        [0.5; 7],
    )
}

/// A 2×3 lake where the ASV at (0, 1) cannot move: land east, the returned other ASVs on
/// every water neighbour; a radius-0 disk.
pub(crate) fn boxed_in() -> (GridMap, Disk, [Cell; 4]) {
    (
        GridMap::from_text("1 1 0\n1 1 1\n").expect("a valid grid"),
        Disk::new(0.0).expect("a valid radius"),
        [
            Cell::new(0, 0),
            Cell::new(1, 0),
            Cell::new(1, 1),
            Cell::new(1, 2),
        ],
    )
}
