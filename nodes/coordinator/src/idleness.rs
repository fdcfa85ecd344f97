//! Idleness maps and the rewards they pay (SYSTEM.md §5, thesis eq. 4 and eq. 9).
//!
//! # The two maps
//!
//! Both start at 1 on every water cell (0 on land) and are capped at 1.
//!
//! * **ASV idleness** `w_A` ages by τ on each ASV fleet move, then drops to 0 inside every
//!   ASV's influence disk. It is what the ASVs are paid to reduce.
//! * **Total idleness** `w_T` ages by τ once per event (ASV move or drone photo; with
//!   `update_only_with_asv`, drone-only events do not age it), then drops to 0 inside the disks
//!   of the ASVs that moved and the squares of the drones that photographed.
//!
//! # Rewards
//!
//! Redundancy `ρ_A(v)`, `ρ_D(v)` counts the ASV disks / drone squares covering `v`, clipped to
//! at least 1 in divisions, so overlapping agents share a cell's worth instead of each
//! claiming it whole.
//!
//! * ASV `i` (eq. 4): `r_i = Σ_{v ∈ N_i} w_A(v)·(ω̂(v) + λ) / ρ_A(v)`,
//! * drone `d` (eq. 9): `r_d = Σ_{v ∈ N_d} w_T(v) / (ρ_D(v)·ρ_A(v))`,
//!
//! over the water cells `N` of the agent's footprint, with `w` aged but not yet reset in this
//! event, `ω̂` the importance estimate and `λ = min_information_importance` (λ > 0 keeps
//! exploration paid where the estimate is 0; λ = 0 is eq. 4 exactly).
use hetpatrol_grid::{Cell, Disk, GridMap, Square};

/// Idleness state of the fleet over one map.
#[derive(Clone, Debug)]
pub struct Idleness {
    water: Vec<bool>,
    /// Row-major indices of the water cells: aging touches only these.
    water_indices: Vec<usize>,
    asv: Vec<f32>,
    total: Vec<f32>,
    tau: f32,
    update_only_with_asv: bool,
    disk: Disk,
    square: Square,
    rho_asv: Vec<u32>,
    rho_drone: Vec<u32>,
    touched: Vec<usize>,
}

/// Which agents acted in an event and where they are now.
#[derive(Clone, Copy, Debug)]
pub struct Acted<'a> {
    /// Per ASV, whether it moved (or held and sampled) in this event: every ASV when the
    /// fleet moves together.
    pub asv_acted: &'a [bool],
    /// Every ASV's cell after the event.
    pub asvs: &'a [Cell],
    /// Every drone's cell after the event.
    pub drones: &'a [Cell],
    /// Per drone, whether it photographed in this event.
    pub drone_acted: &'a [bool],
}

/// Rewards earned in one event; `None` for agents that did not act.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rewards {
    /// Per ASV (eq. 4), when it moved.
    pub asv: Vec<Option<f64>>,
    /// Per drone (eq. 9), when it photographed.
    pub drone: Vec<Option<f64>>,
}

impl Idleness {
    /// Fresh maps (1 on water) over `map`.
    pub fn new(
        map: &GridMap,
        forgetting_factor: f32,
        update_only_with_asv: bool,
        disk: Disk,
        square: Square,
    ) -> Idleness {
        let water = map.water_mask().to_vec();
        let ones: Vec<f32> = water.iter().map(|&w| f32::from(u8::from(w))).collect();
        Idleness {
            asv: ones.clone(),
            total: ones,
            tau: forgetting_factor,
            update_only_with_asv,
            disk,
            square,
            rho_asv: vec![0; water.len()],
            rho_drone: vec![0; water.len()],
            touched: Vec::new(),
            water_indices: (0..water.len()).filter(|&i| water[i]).collect(),
            water,
        }
    }

    /// Back to 1 on every water cell.
    pub fn reset(&mut self) {
        for (i, &w) in self.water.iter().enumerate() {
            let v = f32::from(u8::from(w));
            self.asv[i] = v;
            self.total[i] = v;
        }
    }

    /// ASV idleness, row-major.
    pub fn asv(&self) -> &[f32] {
        &self.asv
    }

    /// Total idleness, row-major.
    pub fn total(&self) -> &[f32] {
        &self.total
    }

    fn age(map: &mut [f32], water: &[usize], tau: f32) {
        for &i in water {
            map[i] = (map[i] + tau).min(1.0);
        }
    }

    /// Applies one event: ages, pays rewards against `importance` (row-major, the current
    /// estimate), then resets the covered cells. `rewards` is reused.
    pub fn update(
        &mut self,
        map: &GridMap,
        acted: Acted<'_>,
        importance: &[f32],
        lambda: f64,
        rewards: &mut Rewards,
    ) {
        let asv_moved = acted.asv_acted.iter().any(|&a| a);
        let drones_acted = acted.drone_acted.iter().any(|&a| a);
        if asv_moved {
            Self::age(&mut self.asv, &self.water_indices, self.tau);
        }
        if asv_moved || (drones_acted && !self.update_only_with_asv) {
            Self::age(&mut self.total, &self.water_indices, self.tau);
        }
        self.count_redundancy(map, acted.asvs, acted.drones);

        rewards.asv.clear();
        rewards.asv.resize(acted.asvs.len(), None);
        rewards.drone.clear();
        rewards.drone.resize(acted.drones.len(), None);
        for (k, &cell) in acted.asvs.iter().enumerate() {
            if acted.asv_acted.get(k).copied().unwrap_or(false) {
                rewards.asv[k] = Some(self.asv_reward(map, cell, importance, lambda));
            }
        }
        for (k, &cell) in acted.drones.iter().enumerate() {
            if acted.drone_acted.get(k).copied().unwrap_or(false) {
                rewards.drone[k] = Some(self.drone_reward(map, cell));
            }
        }
        for (k, &cell) in acted.asvs.iter().enumerate() {
            if acted.asv_acted.get(k).copied().unwrap_or(false) {
                self.reset_asv(map, cell);
            }
        }
        for (k, &cell) in acted.drones.iter().enumerate() {
            if acted.drone_acted.get(k).copied().unwrap_or(false) {
                self.reset_drone(map, cell);
            }
        }
        self.clear_redundancy();
    }

    /// Eq. 4 for an ASV at `cell`, with the redundancy counted last.
    fn asv_reward(&self, map: &GridMap, cell: Cell, importance: &[f32], lambda: f64) -> f64 {
        self.disk
            .water_indices(map, cell)
            .map(|i| {
                let rho = f64::from(self.rho_asv[i].max(1));
                f64::from(self.asv[i]) * (f64::from(importance[i]) + lambda) / rho
            })
            .sum()
    }

    /// Eq. 9 for a drone photographing at `cell`, with the redundancy counted last.
    fn drone_reward(&self, map: &GridMap, cell: Cell) -> f64 {
        self.square
            .water_indices(map, cell)
            .map(|i| {
                let rho = f64::from(self.rho_drone[i].max(1)) * f64::from(self.rho_asv[i].max(1));
                f64::from(self.total[i]) / rho
            })
            .sum()
    }

    fn reset_asv(&mut self, map: &GridMap, cell: Cell) {
        for i in self.disk.water_indices(map, cell) {
            self.asv[i] = 0.0;
            self.total[i] = 0.0;
        }
    }

    fn reset_drone(&mut self, map: &GridMap, cell: Cell) {
        for i in self.square.water_indices(map, cell) {
            self.total[i] = 0.0;
        }
    }

    /// Wall time: both maps age by these amounts (capped at 1), the rates times the time
    /// that passed.
    pub fn age_by(&mut self, asv: f32, total: f32) {
        Self::age(&mut self.asv, &self.water_indices, asv);
        Self::age(&mut self.total, &self.water_indices, total);
    }

    /// Wall time: an ASV reached `cell`. Pays eq. 4 against `importance` with redundancy
    /// from every vehicle's current cell, then resets its disk in both maps.
    pub fn asv_arrived(
        &mut self,
        map: &GridMap,
        cell: Cell,
        positions: (&[Cell], &[Cell]),
        importance: &[f32],
        lambda: f64,
    ) -> f64 {
        self.count_redundancy(map, positions.0, positions.1);
        let r = self.asv_reward(map, cell, importance, lambda);
        self.reset_asv(map, cell);
        self.clear_redundancy();
        r
    }

    /// Wall time: a drone photographed at `cell`. Pays eq. 9 with redundancy from every
    /// vehicle's current cell, then resets its square in the total map.
    pub fn drone_photographed(
        &mut self,
        map: &GridMap,
        cell: Cell,
        positions: (&[Cell], &[Cell]),
    ) -> f64 {
        self.count_redundancy(map, positions.0, positions.1);
        let r = self.drone_reward(map, cell);
        self.reset_drone(map, cell);
        self.clear_redundancy();
        r
    }

    /// Replaces both maps by recovered ones (a restarted coordinator picks up the maps it
    /// published). Values are clamped to `[0, 1]` and land is kept at 0.
    ///
    /// # Errors
    /// When either map does not have the grid's size.
    pub fn restore(&mut self, asv: &[f32], total: &[f32]) -> Result<(), String> {
        if asv.len() != self.asv.len() || total.len() != self.total.len() {
            return Err(format!(
                "idleness maps of {} and {} cells for a grid of {}",
                asv.len(),
                total.len(),
                self.asv.len()
            ));
        }
        for i in 0..self.asv.len() {
            let w = self.water[i];
            self.asv[i] = if w { asv[i].clamp(0.0, 1.0) } else { 0.0 };
            self.total[i] = if w { total[i].clamp(0.0, 1.0) } else { 0.0 };
        }
        Ok(())
    }

    fn count_redundancy(&mut self, map: &GridMap, asvs: &[Cell], drones: &[Cell]) {
        for &cell in asvs {
            for i in self.disk.water_indices(map, cell) {
                self.rho_asv[i] = self.rho_asv[i].saturating_add(1);
                self.touched.push(i);
            }
        }
        for &cell in drones {
            for i in self.square.water_indices(map, cell) {
                self.rho_drone[i] = self.rho_drone[i].saturating_add(1);
                self.touched.push(i);
            }
        }
    }

    fn clear_redundancy(&mut self) {
        for &i in &self.touched {
            self.rho_asv[i] = 0;
            self.rho_drone[i] = 0;
        }
        self.touched.clear();
    }

    /// Mean of a map over water cells.
    pub fn mean(&self, map: &[f32]) -> f64 {
        let (s, n) = map
            .iter()
            .zip(&self.water)
            .filter(|(_, &w)| w)
            .fold((0.0f64, 0usize), |(s, n), (&v, _)| {
                (s + f64::from(v), n + 1)
            });
        s / n.max(1) as f64
    }

    /// `Σ w·ω / |water|`: idleness weighted by importance (thesis eq. 3, the NHPP objective).
    pub fn weighted(&self, map: &[f32], importance: &[f32]) -> f64 {
        let mut s = 0.0f64;
        let mut n = 0usize;
        for i in 0..map.len() {
            if self.water[i] {
                s += f64::from(map[i]) * f64::from(importance[i]);
                n += 1;
            }
        }
        s / n.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup(text: &str, radius: f64, side: usize) -> (GridMap, Idleness) {
        let map = GridMap::from_text(text).expect("valid");
        let idl = Idleness::new(
            &map,
            0.1,
            false,
            Disk::new(radius).expect("valid"),
            Square::new(side).expect("odd"),
        );
        (map, idl)
    }

    const OPEN5: &str = "1 1 1 1 1\n1 1 1 1 1\n1 1 1 1 1\n1 1 1 1 1\n1 1 1 1 1\n";

    #[test]
    fn idleness_after_a_known_sequence() {
        // 1×5 strip, τ = 0.1, radius 0 (an ASV covers its own cell), camera side 1.
        let (map, mut idl) = setup("1 1 1 1 1\n", 0.0, 1);
        let imp = vec![0.0; 5];
        let mut rw = Rewards::default();
        let asv_at = |c| [Cell::new(0, c)];
        // Event 1: ASV at col 0.
        idl.update(
            &map,
            Acted {
                asv_acted: &[true; 1],
                asvs: &asv_at(0),
                drones: &[Cell::new(0, 4)],
                drone_acted: &[false],
            },
            &imp,
            1.0,
            &mut rw,
        );
        assert_eq!(idl.asv(), &[0.0, 1.0, 1.0, 1.0, 1.0]);
        // Event 2: drone photographs col 4: only total ages and resets.
        idl.update(
            &map,
            Acted {
                asv_acted: &[false; 1],
                asvs: &asv_at(0),
                drones: &[Cell::new(0, 4)],
                drone_acted: &[true],
            },
            &imp,
            1.0,
            &mut rw,
        );
        assert_eq!(idl.asv(), &[0.0, 1.0, 1.0, 1.0, 1.0]);
        let t = idl.total();
        assert!(
            (t[0] - 0.1).abs() < 1e-6 && t[4] == 0.0 && t[2] == 1.0,
            "{t:?}"
        );
        // Event 3: ASV moves to col 1.
        idl.update(
            &map,
            Acted {
                asv_acted: &[true; 1],
                asvs: &asv_at(1),
                drones: &[Cell::new(0, 4)],
                drone_acted: &[false],
            },
            &imp,
            1.0,
            &mut rw,
        );
        let a = idl.asv();
        assert!((a[0] - 0.1).abs() < 1e-6 && a[1] == 0.0, "{a:?}");
        let t = idl.total();
        assert!(
            (t[0] - 0.2).abs() < 1e-6 && (t[4] - 0.1).abs() < 1e-6 && t[1] == 0.0,
            "{t:?}"
        );
        assert!((idl.mean(idl.asv()) - (0.1 + 0.0 + 3.0) / 5.0).abs() < 1e-6);
    }

    #[test]
    fn update_only_with_asv_skips_drone_aging() {
        let map = GridMap::from_text("1 1 1\n").expect("valid");
        let mut idl = Idleness::new(
            &map,
            0.1,
            true,
            Disk::new(0.0).expect("r"),
            Square::new(1).expect("s"),
        );
        let mut rw = Rewards::default();
        idl.update(
            &map,
            Acted {
                asv_acted: &[true; 1],
                asvs: &[Cell::new(0, 0)],
                drones: &[Cell::new(0, 2)],
                drone_acted: &[false],
            },
            &[0.0; 3],
            1.0,
            &mut rw,
        );
        idl.update(
            &map,
            Acted {
                asv_acted: &[false; 1],
                asvs: &[Cell::new(0, 0)],
                drones: &[Cell::new(0, 2)],
                drone_acted: &[true],
            },
            &[0.0; 3],
            1.0,
            &mut rw,
        );
        assert_eq!(idl.total(), &[0.0, 1.0, 0.0]);
    }

    #[test]
    fn asv_reward_eq4_with_overlapping_disks() {
        // 5×5 water, radius 1 (5-cell plus). ASVs at (2,1) and (2,2): disks overlap on
        // (2,1) and (2,2). τ = 0.1 ages 1 → 1 (capped). Importance 0.5 everywhere, λ = 1.
        let (map, mut idl) = setup(OPEN5, 1.0, 1);
        let imp = vec![0.5; 25];
        let mut rw = Rewards::default();
        let asvs = [Cell::new(2, 1), Cell::new(2, 2)];
        idl.update(
            &map,
            Acted {
                asv_acted: &[true; 2],
                asvs: &asvs,
                drones: &[],
                drone_acted: &[],
            },
            &imp,
            1.0,
            &mut rw,
        );
        // Each: 3 cells alone (1·1.5/1) + 2 shared (1·1.5/2) = 4.5 + 1.5 = 6.
        assert_eq!(rw.asv, vec![Some(6.0), Some(6.0)]);
        // Next move: ASV 0 stays, its disk reset to 0 then aged to 0.1.
        let asvs = [Cell::new(2, 1), Cell::new(0, 4)];
        idl.update(
            &map,
            Acted {
                asv_acted: &[true; 2],
                asvs: &asvs,
                drones: &[],
                drone_acted: &[],
            },
            &imp,
            0.0,
            &mut rw,
        );
        // ASV 0 alone now: 5 cells at 0.1 · 0.5 = 0.25. ASV 1 at the corner (0,4): 3 water
        // cells; (0,4),(0,3),(1,4) were never covered: 1·0.5 each = 1.5.
        let r0 = rw.asv[0].expect("moved");
        let r1 = rw.asv[1].expect("moved");
        assert!((r0 - 0.25).abs() < 1e-6, "{r0}");
        assert!((r1 - 1.5).abs() < 1e-6, "{r1}");
    }

    #[test]
    fn drone_reward_eq9_divides_by_both_redundancies() {
        // 5×5 water, camera 3×3 at (2,2) and (2,3); one ASV at (2,2) with radius 0.
        let (map, mut idl) = setup(OPEN5, 0.0, 3);
        let mut rw = Rewards::default();
        let drones = [Cell::new(2, 2), Cell::new(2, 3)];
        idl.update(
            &map,
            Acted {
                asv_acted: &[false; 1],
                asvs: &[Cell::new(2, 2)],
                drones: &drones,
                drone_acted: &[true, false],
            },
            &[0.0; 25],
            1.0,
            &mut rw,
        );
        // Drone 0's 9 cells all at w_T = 1 (aged, capped). Columns 2–3 (6 cells) are shared
        // with drone 1's square: /2. Cell (2,2) also holds the ASV: ρ_A = 1 anyway.
        // 3 alone + 6/2 = 6.
        assert_eq!(rw.drone, vec![Some(6.0), None]);
        assert_eq!(rw.asv, vec![None]);
        // Now the ASV covers (2,2) with radius 1 and two ASVs overlap there.
        let (map, mut idl) = setup(OPEN5, 1.0, 3);
        let asvs = [Cell::new(2, 2), Cell::new(1, 2)];
        idl.update(
            &map,
            Acted {
                asv_acted: &[false; 2],
                asvs: &asvs,
                drones: &[Cell::new(2, 2)],
                drone_acted: &[true],
            },
            &[0.0; 25],
            1.0,
            &mut rw,
        );
        // Square rows 1–3 × cols 1–3. ρ_A: (1,2),(2,2) are in both disks → 2; (1,1),(1,3),
        // (2,1),(2,3),(3,2) in one → 1; (3,1),(3,3) in none → clipped to 1. Sum = 7 + 2/2 = 8.
        assert_eq!(rw.drone, vec![Some(8.0)]);
    }

    #[test]
    fn idleness_stays_in_unit_interval() {
        let (map, mut idl) = setup(OPEN5, 1.0, 3);
        let mut rw = Rewards::default();
        for k in 0..50 {
            let c = Cell::new(k % 5, (k * 3) % 5);
            idl.update(
                &map,
                Acted {
                    asv_acted: &[k % 2 == 0; 1],
                    asvs: &[c],
                    drones: &[Cell::new(4 - c.row, c.col)],
                    drone_acted: &[k % 3 == 0],
                },
                &[1.0; 25],
                1.0,
                &mut rw,
            );
            assert!(idl
                .asv()
                .iter()
                .chain(idl.total())
                .all(|v| (0.0..=1.0).contains(v)));
        }
    }
}
