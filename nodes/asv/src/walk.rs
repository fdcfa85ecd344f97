//! What a path pays, move by move (thesis eq. 4, as the coordinator pays it): each move ends
//! in a cell and pays `Σ w_k·(ω̂ + λ)` over that cell's disk, where `w_k` is the ASV idleness
//! aged by τ per move (capped at 1) and reset to 0 where the path sampled before, or where
//! other vehicles' claims reset it. The greedy search and the UCT tree both walk paths with
//! it, stepping back along an undo log instead of copying the idleness map.
use hetpatrol_grid::{Cell, GridMap, Heading};

use crate::{Claimed, Scene};

/// The end of a move of `length` mini-moves along `h` from `from`, stopping before land and
/// before any cell of `blocked`; `None` when the first mini-move cannot be made.
pub(crate) fn move_end(
    map: &GridMap,
    from: Cell,
    h: Heading,
    length: u32,
    blocked: &[Cell],
) -> Option<Cell> {
    let mut at = from;
    for _ in 0..length {
        let next = at.offset(h, 1);
        if !map.is_water(next) || blocked.contains(&next) {
            break;
        }
        at = next;
    }
    (at != from).then_some(at)
}

/// The idleness along one path: the move at which each cell was last reset by this vehicle,
/// with an undo log to step back along the path.
pub(crate) struct Walk<'s, 'a> {
    scene: &'s Scene<'a>,
    claimed: &'s Claimed,
    own: Vec<u8>,
    undo: Vec<(usize, u8)>,
}

impl<'s, 'a> Walk<'s, 'a> {
    pub(crate) fn new(scene: &'s Scene<'a>, claimed: &'s Claimed) -> Self {
        Walk {
            scene,
            claimed,
            own: vec![0; scene.idleness.len()],
            undo: Vec::new(),
        }
    }

    /// `w_k(i)`: idleness of cell `i` when move `k` pays.
    pub(crate) fn aged(&self, i: usize, k: u8) -> f64 {
        let tau = f64::from(self.scene.tau);
        let own = self.own.get(i).copied().unwrap_or(0);
        let other = match self.claimed.at(i) {
            s if s > 0 && s <= k => s,
            _ => 0,
        };
        let since = own.max(other);
        if since > 0 {
            (f64::from(k - since) * tau).min(1.0)
        } else {
            let w0 = f64::from(self.scene.idleness.get(i).copied().unwrap_or(0.0));
            (w0 + f64::from(k) * tau).min(1.0)
        }
    }

    pub(crate) fn reward(&self, end: Cell, k: u8) -> f64 {
        let s = self.scene;
        s.disk
            .water_indices(s.map, end)
            .map(|i| {
                let w = f64::from(s.importance.get(i).copied().unwrap_or(0.0));
                self.aged(i, k) * (w + s.lambda)
            })
            .sum()
    }

    /// The vehicle samples `end`'s disk at move `k`.
    pub(crate) fn visit(&mut self, end: Cell, k: u8) {
        let s = self.scene;
        for i in s.disk.water_indices(s.map, end) {
            if let Some(o) = self.own.get_mut(i) {
                self.undo.push((i, *o));
                *o = k;
            }
        }
    }

    /// Where the path is now, to come back to with [`Walk::rewind_to`].
    pub(crate) fn mark(&self) -> usize {
        self.undo.len()
    }

    /// Back to the state at `mark`, undoing the visits since.
    pub(crate) fn rewind_to(&mut self, mark: usize) {
        while self.undo.len() > mark {
            if let Some((i, o)) = self.undo.pop() {
                self.own[i] = o;
            }
        }
    }

    /// Back to the start of the path.
    pub(crate) fn rewind(&mut self) {
        self.rewind_to(0);
    }

    /// The end of move `k` along `h` from `from`; the first move is stopped by, and may not
    /// end on, a `blocked` cell, as the world moves a vehicle.
    pub(crate) fn step(&self, from: Cell, h: Heading, k: u8, blocked: &[Cell]) -> Option<Cell> {
        let blocked = if k == 1 { blocked } else { &[] };
        let end = move_end(self.scene.map, from, h, self.scene.movement_length, blocked)?;
        (!blocked.contains(&end)).then_some(end)
    }
}
