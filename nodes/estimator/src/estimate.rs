//! One interface for every estimator: the miopic map, the KNN and GP baselines and (feature
//! `vae`) the VAE-UNet. The estimator node holds a `Box<dyn Estimator>` chosen by
//! [`EstimatorKind`], so switching to the trained model is a parameter.
use std::path::{Path, PathBuf};

use hetpatrol_grid::GridMap;

use crate::Observations;

/// An estimate on the grid, row-major, zero on land.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The importance estimate, in [0, 1].
    pub mean: Vec<f32>,
    /// Its standard deviation where the estimator gives one (the VAE's over prior samples).
    pub std: Option<Vec<f32>>,
}

/// Why an estimate could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EstimateError {
    /// The model failed (its message says why).
    #[error("model: {0}")]
    Model(String),
    /// A model was asked for but this build has no `vae` feature.
    #[error("estimator `{0}` needs the VAE-UNet, but this build has no `vae` feature; rebuild with `--features vae` (after scripts/setup-libtorch) or use `--estimator knn`")]
    NoVae(String),
}

/// An estimator: observations in, importance map out.
pub trait Estimator: Send {
    /// Short name (`miopic`, `knn`, `gp`, `vae:<file>`).
    fn name(&self) -> &str;
    /// Estimates the importance map from the observations so far.
    fn estimate(&mut self, obs: &Observations, map: &GridMap) -> Result<Estimate, EstimateError>;

    /// [`Estimator::estimate`] into `out`, reusing its buffers where the estimator can (the
    /// node estimates once per event, so the headless bus should not allocate each time).
    fn estimate_into(
        &mut self,
        obs: &Observations,
        map: &GridMap,
        out: &mut Estimate,
    ) -> Result<(), EstimateError> {
        *out = self.estimate(obs, map)?;
        Ok(())
    }
}

/// The miopic map itself (the last measured value per cell), land zeroed.
#[derive(Clone, Copy, Debug, Default)]
pub struct Miopic;

impl Estimator for Miopic {
    fn name(&self) -> &str {
        "miopic"
    }

    fn estimate_into(
        &mut self,
        obs: &Observations,
        map: &GridMap,
        out: &mut Estimate,
    ) -> Result<(), EstimateError> {
        out.mean.clear();
        out.mean.extend(
            obs.miopic()
                .iter()
                .zip(map.water_mask())
                .map(|(&v, &w)| if w { v } else { 0.0 }),
        );
        out.std = None;
        Ok(())
    }

    fn estimate(&mut self, obs: &Observations, map: &GridMap) -> Result<Estimate, EstimateError> {
        Ok(Estimate {
            mean: obs
                .miopic()
                .iter()
                .zip(map.water_mask())
                .map(|(&v, &w)| if w { v } else { 0.0 })
                .collect(),
            std: None,
        })
    }
}

/// Any estimator, with every cell whose last value is an exact measurement (an ASV's sample
/// cell, an unfiltered snapshot cell, a fish-eye's sharp centre; see [`Observations::exact`])
/// set to that measurement, standard deviation 0.
///
/// A network trained on MSE over the whole lake reproduces the cells it was given only
/// approximately; once a lake is covered that residue is most of its error. The measured
/// value is the best estimate of its cell in a static world, so the published map keeps it.
/// In a world that changes it goes stale, and the estimator's own output can be better.
/// Filtered values (mean, a fish-eye's ring) are left to the estimator, which learned to
/// correct them.
#[derive(Debug)]
pub struct KeepMeasured<E> {
    inner: E,
    name: String,
}

impl<E: Estimator> KeepMeasured<E> {
    /// Wraps `inner`.
    pub fn new(inner: E) -> KeepMeasured<E> {
        let name = format!("{}+measured", inner.name());
        KeepMeasured { inner, name }
    }
}

impl<E: Estimator> Estimator for KeepMeasured<E> {
    fn name(&self) -> &str {
        &self.name
    }

    fn estimate(&mut self, obs: &Observations, map: &GridMap) -> Result<Estimate, EstimateError> {
        let mut e = self.inner.estimate(obs, map)?;
        let water = map.water_mask();
        for (i, (&exact, &v)) in obs.exact().iter().zip(obs.miopic()).enumerate() {
            if exact && water[i] {
                e.mean[i] = v;
                if let Some(std) = e.std.as_mut() {
                    std[i] = 0.0;
                }
            }
        }
        Ok(e)
    }
}

impl Estimator for Box<dyn Estimator> {
    fn name(&self) -> &str {
        self.as_ref().name()
    }

    fn estimate(&mut self, obs: &Observations, map: &GridMap) -> Result<Estimate, EstimateError> {
        self.as_mut().estimate(obs, map)
    }

    fn estimate_into(
        &mut self,
        obs: &Observations,
        map: &GridMap,
        out: &mut Estimate,
    ) -> Result<(), EstimateError> {
        self.as_mut().estimate_into(obs, map, out)
    }
}

/// The symmetries of the grid an estimate is averaged over (test-time ensembling).
///
/// The world has no preferred direction: Shekel peaks, the fleets' moves and the random
/// training lakes are the same mirrored or turned by a quarter. A network learns that
/// only approximately, so its estimates of the mirrored inputs, mirrored back, differ a
/// little, and their mean is closer to the truth than any one of them. Each symmetry costs
/// one network pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Symmetries {
    /// The input as it is: one pass.
    None,
    /// The input and its mirror images across rows, columns and both: four passes.
    Flips,
    /// The four flips of the input and of its transpose: the eight symmetries of a square
    /// grid, eight passes.
    #[default]
    Dihedral,
}

/// When the published estimate keeps the exact measurements ([`KeepMeasured`]): the
/// `keep_measured` parameter.
///
/// A measurement is the best estimate of its cell while the lake stays as it was measured.
/// On a lake that changes it goes stale, and kept, it overwrites what an age-aware model
/// makes of it: on drifting truths the age-aware NoNoise model's W_RMSE goes from 0.164 to
/// 0.235 with the measurements kept (validation seeds). So the default keeps them on a
/// static lake only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KeepMeasuredChoice {
    /// Keep them where the lake does not change (the world's ground truth is static).
    #[default]
    Auto,
    /// Always keep them.
    Always,
    /// Never: the estimator's own output everywhere (the thesis's protocol).
    Never,
}

impl KeepMeasuredChoice {
    /// Whether measurements are kept on a lake that changes (`changing_lake`) or not.
    pub fn keeps(self, changing_lake: bool) -> bool {
        match self {
            KeepMeasuredChoice::Auto => !changing_lake,
            KeepMeasuredChoice::Always => true,
            KeepMeasuredChoice::Never => false,
        }
    }

    /// `auto`, `true` or `false`.
    pub fn name(self) -> &'static str {
        match self {
            KeepMeasuredChoice::Auto => "auto",
            KeepMeasuredChoice::Always => "true",
            KeepMeasuredChoice::Never => "false",
        }
    }
}

impl From<bool> for KeepMeasuredChoice {
    fn from(keep: bool) -> Self {
        if keep {
            KeepMeasuredChoice::Always
        } else {
            KeepMeasuredChoice::Never
        }
    }
}

impl serde::Serialize for KeepMeasuredChoice {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // Always a string, so the ROS parameter keeps one type whatever its value.
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for KeepMeasuredChoice {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        /// A params file may say `true`/`false` as a YAML boolean or as a string.
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Bool(bool),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Bool(b) => Ok(b.into()),
            Raw::Text(t) => [
                KeepMeasuredChoice::Auto,
                KeepMeasuredChoice::Always,
                KeepMeasuredChoice::Never,
            ]
            .into_iter()
            .find(|k| k.name() == t)
            .ok_or_else(|| serde::de::Error::custom(format!("`{t}`: use auto, true or false"))),
        }
    }
}

/// How fast the lake moves away from what was measured: what an age-aware model is told of
/// each measurement's age ([`crate::vae::InputEncoding::channels`]). Other estimators, and
/// models without the freshness input, ignore it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Staleness {
    /// The lake does not change: a measurement stays right for ever (an infinite time
    /// constant, so every measured cell reads fresh).
    #[default]
    Never,
    /// The lake changes as the model's training truths did: the time constant stored in
    /// its weights.
    Trained,
    /// The lake changes with this time constant, in seconds: a measurement this old has
    /// lost as much as one of the trained time constant's age had in training.
    TimeConstant(f64),
}

impl Staleness {
    /// A lake that changes or not, with `time_s` overriding the model's constant where
    /// given.
    pub fn of(changing_lake: bool, time_s: Option<f64>) -> Staleness {
        match (changing_lake, time_s) {
            (false, _) => Staleness::Never,
            (true, None) => Staleness::Trained,
            (true, Some(t)) => Staleness::TimeConstant(t),
        }
    }

    /// The time constant to feed, seconds, given the model's own `trained_s`.
    pub fn time_constant_s(self, trained_s: f64) -> f64 {
        match self {
            Staleness::Never => f64::INFINITY,
            Staleness::Trained => trained_s,
            Staleness::TimeConstant(t) => t,
        }
    }
}

/// Which estimator to build (after [`crate::select`] resolved `auto` and `vae`).
#[derive(Clone, Debug, PartialEq)]
pub enum EstimatorKind {
    /// [`Miopic`].
    Miopic,
    /// [`Knn`](crate::Knn), radius 3, inverse distance.
    Knn,
    /// [`GaussianProcess`](crate::GaussianProcess).
    Gp,
    /// A VAE-UNet weights file.
    Vae(PathBuf),
}

impl EstimatorKind {
    /// Builds the estimator, wrapped in [`KeepMeasured`] when `keep_measured`; a VAE-UNet
    /// averages over `symmetries` with `samples` prior samples, and an age-aware one reads
    /// the values' age as `staleness` says. A VAE file that is missing or corrupt is an
    /// error naming it.
    pub fn build(
        &self,
        keep_measured: bool,
        symmetries: Symmetries,
        samples: i64,
        staleness: Staleness,
    ) -> Result<Box<dyn Estimator>, EstimateError> {
        let est: Box<dyn Estimator> = match self {
            // The miopic map is the measurements: nothing to keep.
            EstimatorKind::Miopic => return Ok(Box::new(Miopic)),
            EstimatorKind::Knn => Box::new(crate::Knn::default()),
            EstimatorKind::Gp => Box::new(crate::GaussianProcess::default()),
            EstimatorKind::Vae(path) => build_vae(path, symmetries, samples, staleness)?,
        };
        Ok(if keep_measured {
            Box::new(KeepMeasured::new(est))
        } else {
            est
        })
    }
}

#[cfg(feature = "vae")]
fn build_vae(
    path: &Path,
    symmetries: Symmetries,
    samples: i64,
    staleness: Staleness,
) -> Result<Box<dyn Estimator>, EstimateError> {
    crate::vae::VaeEstimator::load(path)
        .map(|mut e| {
            e.symmetries = symmetries;
            e.samples = samples;
            e.staleness = staleness;
            Box::new(e) as Box<dyn Estimator>
        })
        .map_err(|e| EstimateError::Model(e.to_string()))
}

#[cfg(not(feature = "vae"))]
fn build_vae(
    path: &Path,
    _: Symmetries,
    _: i64,
    _: Staleness,
) -> Result<Box<dyn Estimator>, EstimateError> {
    Err(EstimateError::NoVae(path.display().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Measurement, MiopicMode};
    use hetpatrol_grid::{Cell, Disk, NoiseKind, Patch, Sample, Square};
    use hetpatrol_protocol::{AgentId, SampleReport, SnapshotReport, Stamp};

    /// An estimator that says 0.5 everywhere, with standard deviation 0.25.
    struct Flat;

    impl Estimator for Flat {
        fn name(&self) -> &str {
            "flat"
        }

        fn estimate(&mut self, _: &Observations, map: &GridMap) -> Result<Estimate, EstimateError> {
            let n = map.rows() * map.cols();
            Ok(Estimate {
                mean: vec![0.5; n],
                std: Some(vec![0.25; n]),
            })
        }
    }

    #[test]
    fn keep_measured_replaces_exact_cells_only() {
        let map = GridMap::from_text("1 1 1 1 1\n1 1 1 1 0\n1 1 1 1 1\n").expect("valid");
        let mut obs = Observations::new(
            &map,
            MiopicMode::Miopic,
            Disk::new(1.0).expect("r"),
            Square::new(3).expect("s"),
            false,
        );
        obs.ingest_sample(
            &map,
            &SampleReport {
                agent: AgentId::asv(0),
                stamp: Stamp::from_nanos(1),
                sequence: 0,
                sample: Sample {
                    cell: Cell::new(0, 0),
                    value: 0.9,
                },
            },
        );
        let square = |t: i64, centre, value| SnapshotReport {
            agent: AgentId::drone(0),
            stamp: Stamp::from_nanos(t),
            sequence: t as u32,
            filter: NoiseKind::NoNoise,
            patch: Patch {
                centre,
                side: 3,
                values: vec![value; 9],
                valid: vec![true; 9],
            },
        };
        obs.ingest_snapshot(&map, &square(2, Cell::new(1, 3), 0.8), Measurement::Exact);
        obs.ingest_snapshot(
            &map,
            &square(3, Cell::new(1, 1), 0.1),
            Measurement::Filtered,
        );
        let mut est = KeepMeasured::new(Flat);
        assert_eq!(est.name(), "flat+measured");
        let e = est.estimate(&obs, &map).expect("estimate");
        let std = e.std.expect("std kept");
        // Columns 0–2 were last written by the filtered square, 3–4 by the exact one; the
        // ASV sample at (0, 0) was overwritten by the filtered square.
        for r in 0..3 {
            for c in 0..5 {
                let i = r * 5 + c;
                if (r, c) == (1, 4) {
                    assert_eq!((e.mean[i], std[i]), (0.5, 0.25), "land is the estimator's");
                } else if c >= 3 {
                    assert_eq!((e.mean[i], std[i]), (0.8, 0.0), "exact ({r},{c})");
                } else {
                    assert_eq!((e.mean[i], std[i]), (0.5, 0.25), "filtered ({r},{c})");
                }
            }
        }
    }
}
