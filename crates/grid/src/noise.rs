//! Camera noise filters applied to a raw capture (SYSTEM.md §4).
//!
//! * **NoNoise** — the identity.
//! * **MeanNoise** (fog) — every value becomes the mean of the whole square; cells off the
//!   map or on land count as 0, as a camera sees them dark.
//! * **FishEyeNoise** — the centre `inner × inner` keeps its values; the border ring is cut
//!   into 8 blocks (4 corners, 4 edges) and each block becomes its own mean. An even `inner`
//!   is bumped to odd; `inner ≥ side − 1` leaves no ring worth the name and degrades to mean.
use std::str::FromStr;

use crate::{fisheye_sharp_centre, Patch};
use serde::{Deserialize, Serialize};

/// A camera noise filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NoiseFilter {
    /// Identity.
    NoNoise,
    /// Mean of the whole square.
    Mean,
    /// Sharp centre of side `inner`, blurred border blocks.
    FishEye {
        /// Side of the sharp centre.
        inner: usize,
    },
}

/// Unknown filter name.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("unknown noise filter {0:?}: expected nonoise, mean or fisheye")]
pub struct UnknownFilter(pub String);

/// A filter as named in parameters and messages, before its fish-eye side is known:
/// `nonoise`, `mean`, `fisheye`. Parsing takes the thesis's names too (`NoNoise`,
/// `MeanNoise`, `FishEyeNoise`, any case); writing always gives the canonical name, so an
/// alias in a params file never reaches the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NoiseKind {
    /// Identity.
    NoNoise,
    /// Fog: the mean of the square.
    Mean,
    /// Sharp centre, blurred ring.
    FishEye,
}

impl NoiseKind {
    /// Every kind.
    pub const ALL: [NoiseKind; 3] = [NoiseKind::NoNoise, NoiseKind::Mean, NoiseKind::FishEye];

    /// Parses a name or alias, case-insensitively.
    ///
    /// # Errors
    /// [`UnknownFilter`] naming the text.
    pub fn parse(name: &str) -> Result<NoiseKind, UnknownFilter> {
        match name.trim().to_ascii_lowercase().as_str() {
            "nonoise" | "no_noise" | "none" => Ok(NoiseKind::NoNoise),
            // The thesis calls the mean filter fog.
            "mean" | "meannoise" | "fog" => Ok(NoiseKind::Mean),
            "fisheye" | "fish_eye" | "fish-eye" | "fisheyenoise" => Ok(NoiseKind::FishEye),
            _ => Err(UnknownFilter(name.to_owned())),
        }
    }

    /// The canonical name: `nonoise`, `mean`, `fisheye`.
    pub fn name(self) -> &'static str {
        match self {
            NoiseKind::NoNoise => "nonoise",
            NoiseKind::Mean => "mean",
            NoiseKind::FishEye => "fisheye",
        }
    }

    /// The filter of this kind, with `fisheye_side` for a fish-eye.
    pub fn filter(self, fisheye_side: usize) -> NoiseFilter {
        match self {
            NoiseKind::NoNoise => NoiseFilter::NoNoise,
            NoiseKind::Mean => NoiseFilter::Mean,
            NoiseKind::FishEye => NoiseFilter::FishEye {
                inner: fisheye_side,
            },
        }
    }
}

impl std::fmt::Display for NoiseKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for NoiseKind {
    type Err = UnknownFilter;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        NoiseKind::parse(s)
    }
}

impl Serialize for NoiseKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for NoiseKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        NoiseKind::parse(&s).map_err(serde::de::Error::custom)
    }
}

impl NoiseFilter {
    /// Builds a filter from its name (`nonoise`, `mean`, `fisheye`, or an alias) and the
    /// fish-eye side.
    ///
    /// # Errors
    /// [`UnknownFilter`].
    pub fn from_name(name: &str, fisheye_side: usize) -> Result<NoiseFilter, UnknownFilter> {
        Ok(NoiseKind::parse(name)?.filter(fisheye_side))
    }

    /// Its kind.
    pub fn kind(self) -> NoiseKind {
        match self {
            NoiseFilter::NoNoise => NoiseKind::NoNoise,
            NoiseFilter::Mean => NoiseKind::Mean,
            NoiseFilter::FishEye { .. } => NoiseKind::FishEye,
        }
    }

    /// The filter's canonical name, as used in params, messages and file names.
    pub fn name(self) -> &'static str {
        self.kind().name()
    }

    /// Filters `raw` into `out` (reused). Validity flags are copied: the filter changes
    /// values, not which cells a consumer may write.
    pub fn apply(self, raw: &Patch, out: &mut Patch) {
        out.centre = raw.centre;
        out.side = raw.side;
        out.values.clear();
        out.values.extend_from_slice(&raw.values);
        out.valid.clear();
        out.valid.extend_from_slice(&raw.valid);
        let side = raw.side;
        match self {
            NoiseFilter::NoNoise => {}
            NoiseFilter::Mean => mean_block(&mut out.values, side, 0..side, 0..side),
            NoiseFilter::FishEye { inner } => {
                let Some(sharp) = fisheye_sharp_centre(side, inner) else {
                    mean_block(&mut out.values, side, 0..side, 0..side);
                    return;
                };
                let bands = [0..sharp.start, sharp.clone(), sharp.end..side];
                for (bi, rows) in bands.iter().enumerate() {
                    for (bj, cols) in bands.iter().enumerate() {
                        if bi == 1 && bj == 1 {
                            continue;
                        }
                        mean_block(&mut out.values, side, rows.clone(), cols.clone());
                    }
                }
            }
        }
    }
}

impl FromStr for NoiseFilter {
    type Err = UnknownFilter;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        NoiseFilter::from_name(s, 5)
    }
}

/// Replaces the block `rows × cols` of a row-major `side`-wide square by its mean.
fn mean_block(
    values: &mut [f32],
    side: usize,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
) {
    let n = rows.len() * cols.len();
    if n == 0 {
        return;
    }
    let mut sum = 0.0f64;
    for r in rows.clone() {
        for c in cols.clone() {
            sum += f64::from(values[r * side + c]);
        }
    }
    let mean = (sum / n as f64) as f32;
    for r in rows {
        for c in cols.clone() {
            values[r * side + c] = mean;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Cell, GridMap, Square};

    fn block(side: usize) -> Patch {
        let n = side * side;
        Patch {
            centre: Cell::new(4, 4),
            side,
            values: (0..n).map(|k| k as f32).collect(),
            valid: vec![true; n],
        }
    }

    #[test]
    fn nonoise_is_identity() {
        let raw = block(9);
        let mut out = block(1);
        NoiseFilter::NoNoise.apply(&raw, &mut out);
        assert_eq!(out, raw);
    }

    #[test]
    fn mean_replaces_everything_by_the_mean_of_81() {
        let raw = block(9);
        let mut out = block(1);
        NoiseFilter::Mean.apply(&raw, &mut out);
        assert!(out.values.iter().all(|&v| (v - 40.0).abs() < 1e-5));
    }

    #[test]
    fn fisheye_on_a_known_block() {
        // Values k = 9r + c. Inner 5 keeps rows/cols 2..=6; the ring is 8 blocks.
        let raw = block(9);
        let mut out = block(1);
        NoiseFilter::FishEye { inner: 5 }.apply(&raw, &mut out);
        let v = |r: usize, c: usize| out.values[r * 9 + c];
        // Centre untouched.
        assert_eq!(v(4, 4), 40.0);
        assert_eq!(v(2, 6), 24.0);
        // Top-left corner 2×2: {0, 1, 9, 10} → 5.
        assert_eq!(v(0, 0), 5.0);
        assert_eq!(v(1, 1), 5.0);
        // Top edge 2×5: rows 0–1, cols 2–6: mean = (4 + 13) / 2 = 8.5.
        assert_eq!(v(0, 2), 8.5);
        assert_eq!(v(1, 6), 8.5);
        // Left edge 5×2: rows 2–6, cols 0–1: mean = 9·4 + 0.5 = 36.5.
        assert_eq!(v(4, 0), 36.5);
        // Bottom-right corner 2×2: {70, 71, 79, 80} → 75.
        assert_eq!(v(8, 8), 75.0);
        // Right edge: rows 2–6, cols 7–8: 36 + 7.5 = 43.5.
        assert_eq!(v(3, 8), 43.5);
    }

    #[test]
    fn fisheye_at_the_map_border_averages_off_map_zeros() {
        // Drone in the top-left water corner of an all-water 6×6 map: rows/cols −4..=4.
        let map = GridMap::from_text(&"1 1 1 1 1 1\n".repeat(6)).expect("valid");
        let field = vec![1.0f32; 36];
        let raw = Patch::read(&map, &field, Square::new(9).expect("odd"), Cell::new(0, 0));
        let mut out = block(1);
        NoiseFilter::FishEye { inner: 5 }.apply(&raw, &mut out);
        let v = |r: usize, c: usize| out.values[r * 9 + c];
        // Centre block rows/cols 2..=6 ↔ grid −2..=2: in-grid cells keep 1, off-map 0.
        assert_eq!(v(4, 4), 1.0);
        assert_eq!(v(2, 2), 0.0);
        // Bottom edge rows 7–8 (grid 3–4), cols 2–6 (grid −2..=2): 6 of 10 in grid.
        assert!((v(7, 4) - 0.6).abs() < 1e-6);
        // Bottom-right corner (grid 3–4 × 3–4): all in grid.
        assert_eq!(v(8, 8), 1.0);
        // Top-left corner is entirely off the map.
        assert_eq!(v(0, 0), 0.0);
        assert_eq!(out.valid, raw.valid);
        // Mean over 81 with 25 in grid.
        NoiseFilter::Mean.apply(&raw, &mut out);
        assert!((out.values[0] - 25.0 / 81.0).abs() < 1e-6);
    }

    #[test]
    fn fisheye_generalises_and_degrades() {
        // Side 7, inner 3: border 2, corners 2×2.
        let raw = block(7);
        let mut out = block(1);
        NoiseFilter::FishEye { inner: 3 }.apply(&raw, &mut out);
        assert_eq!(out.values[3 * 7 + 3], 24.0);
        assert_eq!(out.values[0], (0.0 + 1.0 + 7.0 + 8.0) / 4.0);
        // Even inner 4 is bumped to 5 on a 9-square: same as inner 5.
        let raw = block(9);
        let mut a = block(1);
        let mut b = block(1);
        NoiseFilter::FishEye { inner: 4 }.apply(&raw, &mut a);
        NoiseFilter::FishEye { inner: 5 }.apply(&raw, &mut b);
        assert_eq!(a, b);
        // Inner 8 (≥ side − 1) degrades to the mean.
        NoiseFilter::FishEye { inner: 8 }.apply(&raw, &mut a);
        NoiseFilter::Mean.apply(&raw, &mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn names_parse_with_aliases_and_print_canonically() {
        for (alias, kind) in [
            ("FishEye", NoiseKind::FishEye),
            ("FISHEYENOISE", NoiseKind::FishEye),
            ("MeanNoise", NoiseKind::Mean),
            ("none", NoiseKind::NoNoise),
            ("fog", NoiseKind::Mean),
            ("fish-eye", NoiseKind::FishEye),
        ] {
            assert_eq!(NoiseKind::parse(alias), Ok(kind));
            let yaml: NoiseKind = serde_json::from_str(&format!("{alias:?}")).expect("alias");
            assert_eq!(
                serde_json::to_string(&yaml).expect("ser"),
                format!("{:?}", kind.name())
            );
        }
        assert!(serde_json::from_str::<NoiseKind>("\"infrared\"").is_err());
        assert_eq!("mean".parse::<NoiseFilter>(), Ok(NoiseFilter::Mean));
        assert_eq!(
            NoiseFilter::from_name("FishEye", 3),
            Ok(NoiseFilter::FishEye { inner: 3 })
        );
        assert!("blur".parse::<NoiseFilter>().is_err());
    }
}
