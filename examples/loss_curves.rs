//! Draws the loss curves of several `hetpatrol train` runs on one chart, so that two runs
//! trained side by side (a model and its control) can be compared at a glance.
//!
//! ```bash
//! cargo run --release --example loss_curves -- models/nonoise_dynamic_loss.png \
//!     "age-aware=runs/nonoise_fresh/loss.csv" "two inputs=runs/nonoise_plain/loss.csv"
//! ```
//!
//! Each `LABEL=CSV` adds that run's validation masked MSE and its training masked MSE per
//! optimiser step (the columns `hetpatrol train` writes to `loss.csv`).
use std::path::Path;

use anyhow::{bail, Context, Result};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((out, runs)) = args.split_first() else {
        bail!("usage: loss_curves OUT.png LABEL=loss.csv [LABEL=loss.csv …]");
    };
    let mut series = Vec::new();
    for run in runs {
        let (label, csv) = run
            .split_once('=')
            .with_context(|| format!("`{run}`: expected LABEL=path/to/loss.csv"))?;
        let text = std::fs::read_to_string(csv).with_context(|| format!("reading {csv}"))?;
        let (mut val, mut train) = (Vec::new(), Vec::new());
        for (n, line) in text.lines().enumerate().skip(1) {
            let f: Vec<f64> = line
                .split(',')
                .map(str::parse)
                .collect::<Result<_, _>>()
                .with_context(|| format!("{csv}:{}: not a row of numbers", n + 1))?;
            let [_, step, _, _, mse, _, _, v] = f[..] else {
                bail!("{csv}:{}: expected the 8 columns of loss.csv", n + 1);
            };
            val.push((step, v));
            train.push((step, mse));
        }
        series.push((format!("{label}: validation masked MSE"), val));
        series.push((format!("{label}: training masked MSE"), train));
    }
    hetpatrol_render::plot_lines(
        Path::new(out),
        "masked MSE per epoch, run beside run",
        "optimiser step",
        "masked MSE (log)",
        &series,
        true,
    )?;
    println!("wrote {out}");
    Ok(())
}
