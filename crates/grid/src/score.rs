//! Error metrics of an estimate against the ground truth, over water cells (SYSTEM.md §8).
//!
//! * `MSE = Σ (P − Y)² / |water|`, `RMSE = √MSE`,
//! * `W_RMSE = √(Σ (P − Y)²·Y / Σ Y)`: errors weighted by the true concentration, so missing a
//!   bloom costs more than missing clean water,
//! * `R² = 1 − Σ (Y − P)² / Σ (Y − Ȳ)²`.
//!
//! Land is excluded everywhere (the reference counts land in the MSE numerator, a defect we
//! do not reproduce).
use serde::{Deserialize, Serialize};

/// Metrics of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Mean squared error.
    pub mse: f64,
    /// Root mean squared error.
    pub rmse: f64,
    /// Importance-weighted RMSE.
    pub w_rmse: f64,
    /// Coefficient of determination (NaN when the truth is flat).
    pub r2: f64,
}

/// Scores `prediction` against `truth` (row-major) over the cells where `water` is true.
pub fn score(prediction: &[f32], truth: &[f32], water: &[bool]) -> Scores {
    let mut n = 0usize;
    let mut se = 0.0f64;
    let mut wse = 0.0f64;
    let mut wsum = 0.0f64;
    let mut ysum = 0.0f64;
    for i in 0..water.len() {
        if water[i] {
            let y = f64::from(truth[i]);
            let e = f64::from(prediction[i]) - y;
            se += e * e;
            wse += e * e * y;
            wsum += y;
            ysum += y;
            n += 1;
        }
    }
    if n == 0 {
        return Scores {
            mse: f64::NAN,
            rmse: f64::NAN,
            w_rmse: f64::NAN,
            r2: f64::NAN,
        };
    }
    let mean = ysum / n as f64;
    let mut tss = 0.0f64;
    for i in 0..water.len() {
        if water[i] {
            let d = f64::from(truth[i]) - mean;
            tss += d * d;
        }
    }
    let mse = se / n as f64;
    Scores {
        mse,
        rmse: mse.sqrt(),
        w_rmse: if wsum > 0.0 {
            (wse / wsum).sqrt()
        } else {
            f64::NAN
        },
        r2: if tss > 0.0 { 1.0 - se / tss } else { f64::NAN },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_frame() {
        // Water: cells 0..3; cell 3 is land and must be ignored.
        let water = [true, true, true, false];
        let truth = [0.0, 0.5, 1.0, 0.0];
        let pred = [0.1, 0.5, 0.7, 0.9];
        let s = score(&pred, &truth, &water);
        // Errors 0.1, 0, −0.3 → SE 0.1: MSE = 0.1/3.
        assert!((s.mse - 0.1 / 3.0).abs() < 1e-7);
        assert!((s.rmse - (0.1f64 / 3.0).sqrt()).abs() < 1e-7);
        // Weighted: (0.01·0 + 0 + 0.09·1) / 1.5.
        assert!((s.w_rmse - (0.09f64 / 1.5).sqrt()).abs() < 1e-7);
        // TSS around mean 0.5: 0.25 + 0 + 0.25.
        assert!((s.r2 - (1.0 - 0.1 / 0.5)).abs() < 1e-6);
    }

    #[test]
    fn perfect_and_degenerate() {
        let s = score(&[0.2, 0.4], &[0.2, 0.4], &[true, true]);
        assert_eq!((s.mse, s.w_rmse, s.r2), (0.0, 0.0, 1.0));
        let s = score(&[0.2], &[0.0], &[true]);
        assert!(s.w_rmse.is_nan() && s.r2.is_nan());
        assert!(score(&[0.0], &[0.0], &[false]).mse.is_nan());
    }
}
