//! Choosing the node's [`Estimator`] from its `estimator` parameter and the fleet.
//!
//! | `estimator` | what runs |
//! |---|---|
//! | `auto` (default) | the shipped VAE-UNet for this fleet and lake (`<models_dir>/<shipped_model>`; the age-aware one where the world's truth drifts) when the build has the `vae` feature and the file exists, else `miopic` (with a warning saying why) |
//! | `miopic` | the miopic map itself |
//! | `knn` | the KNN baseline: the fallback without libtorch |
//! | `gp` | the Gaussian-process baseline |
//! | `vae` | the shipped VAE-UNet for this fleet; an error if it is missing |
//! | `path/to/model.safetensors` | that VAE-UNet weights file |
//!
//! The mission is described by its drones' camera (`None` for an ASV-only fleet, else the
//! noise filter) and by whether its lake changes ([`ModelFleet`]); [`shipped_model`] picks
//! the file from them.
use std::fmt;
use std::path::{Path, PathBuf};

use hetpatrol_grid::NoiseKind;
use serde::{Deserialize, Serialize};

use crate::{Estimator, EstimatorKind, EstimatorParams};

/// The `estimator` parameter, parsed once.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum EstimatorChoice {
    /// The shipped model for the fleet if there is one, else the miopic map.
    #[default]
    Auto,
    /// The miopic map.
    Miopic,
    /// The KNN baseline.
    Knn,
    /// The Gaussian-process baseline.
    Gp,
    /// The shipped model for the fleet, or an error.
    Vae,
    /// A VAE-UNet weights file.
    File(PathBuf),
}

/// The names `estimator` takes besides a `.safetensors` path.
pub const ESTIMATOR_NAMES: [&str; 5] = ["auto", "miopic", "knn", "gp", "vae"];

impl EstimatorChoice {
    /// Parses `auto`, `miopic`, `knn`, `gp`, `vae` or a path ending in `.safetensors`.
    ///
    /// # Errors
    /// [`SelectError::Unknown`].
    pub fn parse(s: &str) -> Result<EstimatorChoice, SelectError> {
        Ok(match s {
            "auto" => EstimatorChoice::Auto,
            "miopic" => EstimatorChoice::Miopic,
            "knn" => EstimatorChoice::Knn,
            "gp" => EstimatorChoice::Gp,
            "vae" => EstimatorChoice::Vae,
            p if p.ends_with(".safetensors") && p.len() > ".safetensors".len() => {
                EstimatorChoice::File(PathBuf::from(p))
            }
            other => return Err(SelectError::Unknown(other.to_owned())),
        })
    }
}

impl fmt::Display for EstimatorChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EstimatorChoice::Auto => f.write_str("auto"),
            EstimatorChoice::Miopic => f.write_str("miopic"),
            EstimatorChoice::Knn => f.write_str("knn"),
            EstimatorChoice::Gp => f.write_str("gp"),
            EstimatorChoice::Vae => f.write_str("vae"),
            EstimatorChoice::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl Serialize for EstimatorChoice {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for EstimatorChoice {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        EstimatorChoice::parse(&s).map_err(serde::de::Error::custom)
    }
}

/// How the lake's truth changes during a mission: the `lake_dynamics` parameter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LakeDynamics {
    /// As the simulated world's ground truth does (`world_sim:ground_truth`).
    #[default]
    Auto,
    /// The truth stays as it was measured.
    Static,
    /// Patches come and go now and then (the simulator's `peak_change`), but do not move.
    Changing,
    /// Patches drift all the time (the simulator's `dynamic`), whether or not some also come
    /// and go.
    Drifting,
}

impl LakeDynamics {
    /// What a simulated truth does: it drifts, or its peaks come and go (`changes`), or
    /// neither.
    pub fn of_truth(changes: bool, drifts: bool) -> LakeDynamics {
        match (changes, drifts) {
            (_, true) => LakeDynamics::Drifting,
            (true, false) => LakeDynamics::Changing,
            (false, false) => LakeDynamics::Static,
        }
    }

    /// This, with `auto` resolved to `simulated`.
    pub fn or(self, simulated: LakeDynamics) -> LakeDynamics {
        match self {
            LakeDynamics::Auto => simulated,
            d => d,
        }
    }

    /// The truth changes: measurements go stale.
    pub fn changes(self) -> bool {
        matches!(self, LakeDynamics::Changing | LakeDynamics::Drifting)
    }
}

/// What the table of shipped models asks of a mission.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ModelFleet {
    /// The drones' noise filter; `None` for an ASV-only fleet.
    pub drones: Option<NoiseKind>,
    /// How the lake changes (resolved: `auto` counts as static). On a lake that changes,
    /// measurements go stale, so they are not kept over the estimate
    /// ([`KeepMeasuredChoice::Auto`](crate::KeepMeasuredChoice)), and an age-aware model reads
    /// how old each one is; on a drifting one the age-aware model serves better than the
    /// static one (peaks that only come and go now and then are better left to the static
    /// model; see the README's "Lakes that change").
    pub lake: LakeDynamics,
}

impl ModelFleet {
    /// A fleet on a lake that does not change.
    pub fn of(drones: Option<NoiseKind>) -> ModelFleet {
        ModelFleet::on(drones, LakeDynamics::Static)
    }

    /// A fleet on a lake of `dynamics`.
    pub fn on(drones: Option<NoiseKind>, lake: LakeDynamics) -> ModelFleet {
        ModelFleet { drones, lake }
    }
}

/// The shipped model's file name (under `models/`) for a mission: `nodrone` without drones,
/// else by the drones' noise filter; on a drifting lake, the age-aware `nonoise_dynamic`
/// for the NoNoise fleet (the other fleets have no age-aware model and keep theirs). The
/// shipped FishEyeNoise model was trained with drone-visited squares
/// (`influence_drone_visited_map: true`), the others without, as in the thesis. The one
/// table of shipped model names: training names its output after it.
pub fn shipped_model(fleet: ModelFleet) -> &'static str {
    match (fleet.drones, fleet.lake == LakeDynamics::Drifting) {
        (None, _) => "nodrone.safetensors",
        (Some(NoiseKind::NoNoise), false) => "nonoise.safetensors",
        (Some(NoiseKind::NoNoise), true) => "nonoise_dynamic.safetensors",
        (Some(NoiseKind::FishEye), _) => "fisheye.safetensors",
        (Some(NoiseKind::Mean), _) => "mean.safetensors",
    }
}

/// [`shipped_model`] under `models_dir`.
pub fn shipped_model_path(models_dir: &Path, fleet: ModelFleet) -> PathBuf {
    models_dir.join(shipped_model(fleet))
}

/// The estimator picked, before it is built.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// What to build.
    pub kind: EstimatorKind,
    /// Why `auto` fell back to `miopic`, to log as a warning.
    pub fallback: Option<String>,
}

/// Why the configured estimator cannot run. Every message names the file or parameter and
/// what to do.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SelectError {
    /// An `estimator` value that is neither a known name nor a `.safetensors` path.
    #[error("parameter `estimator`: unknown estimator `{0}`: use auto, miopic, knn, gp, vae or a path to a .safetensors model")]
    Unknown(String),
    /// A VAE was asked for but the build lacks the `vae` feature.
    #[error("parameter `estimator`: `{0}` needs the VAE-UNet, but this build lacks the `vae` feature; rebuild with `--features vae` (after scripts/setup-libtorch) or use `estimator: knn` (`--estimator knn`)")]
    NoVae(String),
    /// The weights file does not exist.
    #[error("parameter `estimator`: VAE-UNet model file `{0}` not found; train one with `hetpatrol train`, set `models_dir` or `estimator` to where it is, or use `estimator: knn` (`--estimator knn`)")]
    Missing(PathBuf),
    /// The weights file exists but cannot be loaded.
    #[error("parameter `estimator`: cannot load VAE-UNet model file `{path}`: {why}; replace the file (`hetpatrol train`) or use `estimator: knn` (`--estimator knn`)")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The loader's message.
        why: String,
    },
}

/// Picks the estimator for `params` and the mission, with the `vae` feature of this build.
///
/// # Errors
/// See [`SelectError`].
pub fn choose(params: &EstimatorParams, fleet: ModelFleet) -> Result<Choice, SelectError> {
    choose_with(params, fleet, cfg!(feature = "vae"))
}

/// [`choose`] as if the build had (`vae`) or lacked the `vae` feature.
///
/// # Errors
/// See [`SelectError`].
pub fn choose_with(
    params: &EstimatorParams,
    fleet: ModelFleet,
    vae: bool,
) -> Result<Choice, SelectError> {
    let dir = Path::new(&params.models_dir);
    let model = |path: PathBuf, name: &str| -> Result<Choice, SelectError> {
        if !vae {
            return Err(SelectError::NoVae(name.to_owned()));
        }
        if !path.is_file() {
            return Err(SelectError::Missing(path));
        }
        Ok(Choice {
            kind: EstimatorKind::Vae(path),
            fallback: None,
        })
    };
    let plain = |kind| Choice {
        kind,
        fallback: None,
    };
    match &params.estimator {
        EstimatorChoice::Auto => {
            let path = shipped_model_path(dir, fleet);
            let why = if !vae {
                "this build lacks the `vae` feature".to_owned()
            } else if path.is_file() {
                return Ok(plain(EstimatorKind::Vae(path)));
            } else {
                format!("the shipped model `{}` is missing", path.display())
            };
            Ok(Choice {
                kind: EstimatorKind::Miopic,
                fallback: Some(format!(
                    "estimator `auto`: {why}; publishing the miopic map (set `estimator: knn` for the KNN baseline)"
                )),
            })
        }
        EstimatorChoice::Vae => model(shipped_model_path(dir, fleet), "vae"),
        EstimatorChoice::File(path) => model(path.clone(), &path.display().to_string()),
        EstimatorChoice::Miopic => Ok(plain(EstimatorKind::Miopic)),
        EstimatorChoice::Knn => Ok(plain(EstimatorKind::Knn)),
        EstimatorChoice::Gp => Ok(plain(EstimatorKind::Gp)),
    }
}

/// Picks and builds the estimator (see [`choose`]); returns it and the `auto` fallback
/// warning, if any. The one place an estimator is made from parameters: the node and the
/// evaluation both come here.
///
/// # Errors
/// See [`SelectError`]; a file that fails to load is [`SelectError::Corrupt`].
pub fn build(
    params: &EstimatorParams,
    fleet: ModelFleet,
) -> Result<(Box<dyn Estimator>, Option<String>), SelectError> {
    let choice = choose(params, fleet)?;
    let est = choice
        .kind
        .build(
            params.keep_measured.keeps(fleet.lake.changes()),
            params.symmetries,
            params.prior_samples,
            params.staleness(fleet.lake),
        )
        .map_err(|e| match &choice.kind {
            EstimatorKind::Vae(path) => SelectError::Corrupt {
                path: path.clone(),
                why: e.to_string(),
            },
            _ => SelectError::Unknown(format!("{}: {e}", params.estimator)),
        })?;
    Ok((est, choice.fallback))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::KeepMeasuredChoice;
    use hetpatrol_params::Validate;

    fn params(estimator: &str, models_dir: &str) -> EstimatorParams {
        EstimatorParams {
            estimator: EstimatorChoice::parse(estimator).unwrap(),
            models_dir: models_dir.to_owned(),
            ..EstimatorParams::default()
        }
    }

    const NONOISE: ModelFleet = ModelFleet {
        drones: Some(NoiseKind::NoNoise),
        lake: LakeDynamics::Static,
    };

    #[test]
    fn defaults_are_auto_and_models() {
        let p = EstimatorParams::default();
        assert_eq!(p.estimator, EstimatorChoice::Auto);
        assert_eq!(p.models_dir, "models");
        assert!(p.validate().is_ok());
    }

    #[test]
    fn parsing_accepts_the_names_and_paths_and_rejects_the_rest() {
        for ok in ESTIMATOR_NAMES
            .iter()
            .copied()
            .chain(["/x/y.safetensors", "m.safetensors"])
        {
            let c = EstimatorChoice::parse(ok).unwrap();
            assert_eq!(c.to_string(), ok);
        }
        for bad in ["", "KNN", "vae-unet", "/x/y.pt", "models/", ".safetensors"] {
            let e = EstimatorChoice::parse(bad).unwrap_err();
            assert!(e.to_string().contains("estimator"), "{bad}: {e}");
        }
    }

    #[test]
    fn plain_names_choose_their_estimator() {
        for (name, kind) in [
            ("miopic", EstimatorKind::Miopic),
            ("knn", EstimatorKind::Knn),
            ("gp", EstimatorKind::Gp),
        ] {
            for vae in [false, true] {
                let c = choose_with(&params(name, "models"), NONOISE, vae).unwrap();
                assert_eq!(c.kind, kind);
                assert_eq!(c.fallback, None);
            }
        }
        let (e, warn) = build(&params("knn", "models"), NONOISE).unwrap();
        assert_eq!(e.name(), "knn+measured");
        assert!(warn.is_none());
        let raw = EstimatorParams {
            keep_measured: KeepMeasuredChoice::Never,
            ..params("knn", "models")
        };
        assert_eq!(build(&raw, NONOISE).unwrap().0.name(), "knn");
        // `auto` keeps the measurements on a static lake only.
        let changing = ModelFleet {
            lake: LakeDynamics::Changing,
            ..NONOISE
        };
        let (e, _) = build(&params("knn", "models"), changing).unwrap();
        assert_eq!(e.name(), "knn");
        let kept = EstimatorParams {
            keep_measured: KeepMeasuredChoice::Always,
            ..params("knn", "models")
        };
        assert_eq!(build(&kept, changing).unwrap().0.name(), "knn+measured");
        let (e, _) = build(&params("miopic", "models"), NONOISE).unwrap();
        assert_eq!(e.name(), "miopic", "the miopic map is never wrapped");
    }

    #[test]
    fn one_table_of_shipped_models() {
        assert_eq!(shipped_model(ModelFleet::of(None)), "nodrone.safetensors");
        for k in NoiseKind::ALL {
            assert_eq!(
                shipped_model(ModelFleet::of(Some(k))),
                format!("{}.safetensors", k.name())
            );
        }
        let drifting = |drones| ModelFleet::on(drones, LakeDynamics::Drifting);
        assert_eq!(
            shipped_model(drifting(Some(NoiseKind::NoNoise))),
            "nonoise_dynamic.safetensors"
        );
        // Peaks that only come and go: the static model.
        let peaks = ModelFleet::on(Some(NoiseKind::NoNoise), LakeDynamics::Changing);
        assert_eq!(shipped_model(peaks), "nonoise.safetensors");
        // Fleets without an age-aware model keep their own.
        assert_eq!(shipped_model(drifting(None)), "nodrone.safetensors");
        assert_eq!(
            shipped_model(drifting(Some(NoiseKind::Mean))),
            "mean.safetensors"
        );
    }

    #[test]
    fn auto_falls_back_to_miopic_saying_why() {
        let dir = std::env::temp_dir().join(format!("hetpatrol-select-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let d = dir.display().to_string();
        let c = choose_with(&params("auto", &d), NONOISE, false).unwrap();
        assert_eq!(c.kind, EstimatorKind::Miopic);
        assert!(c.fallback.unwrap().contains("`vae` feature"));
        let c = choose_with(&params("auto", &d), NONOISE, true).unwrap();
        assert_eq!(c.kind, EstimatorKind::Miopic);
        assert!(c.fallback.unwrap().contains("nonoise.safetensors"));
        std::fs::write(dir.join("nodrone.safetensors"), b"x").unwrap();
        let c = choose_with(&params("auto", &d), ModelFleet::of(None), true).unwrap();
        assert_eq!(c.kind, EstimatorKind::Vae(dir.join("nodrone.safetensors")));
        assert_eq!(c.fallback, None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn vae_and_paths_are_errors_naming_the_file_and_the_fix() {
        let f = ModelFleet::of(Some(NoiseKind::Mean));
        let e = choose_with(&params("/nonexistent/model.safetensors", "models"), f, true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/model.safetensors"), "{e}");
        assert!(e.contains("not found") && e.contains("knn"), "{e}");
        let e = choose_with(
            &params("/nonexistent/model.safetensors", "models"),
            f,
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("/nonexistent/model.safetensors"), "{e}");
        assert!(
            e.contains("`vae` feature") && e.contains("--features vae"),
            "{e}"
        );
        assert!(e.contains("knn"), "{e}");
        let e = choose_with(&params("vae", "/nonexistent"), f, true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/mean.safetensors"), "{e}");
        let e = choose_with(&params("vae", "/nonexistent"), f, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`vae` feature"), "{e}");
        // And through `build`, whatever this build has.
        let e = build(&params("/nonexistent/model.safetensors", "models"), f)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("/nonexistent/model.safetensors"), "{e}");
        if cfg!(feature = "vae") {
            assert!(e.contains("not found"), "{e}");
        } else {
            assert!(e.contains("lacks the `vae` feature"), "{e}");
        }
    }

    #[cfg(feature = "vae")]
    #[test]
    fn a_corrupt_file_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("hetpatrol-corrupt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.safetensors");
        std::fs::write(&path, b"not a model").unwrap();
        let e = build(&params(&path.display().to_string(), "models"), NONOISE)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(&path.display().to_string()), "{e}");
        assert!(e.contains("knn"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
