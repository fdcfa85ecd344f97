//! Choosing the node's [`Estimator`] from its `estimator` parameter and the fleet.
//!
//! | `estimator` | what runs |
//! |---|---|
//! | `auto` (default) | the shipped VAE-UNet for this fleet (`<models_dir>/<shipped_model>`) when the build has the `vae` feature and the file exists, else `miopic` (with a warning saying why) |
//! | `miopic` | the miopic map itself |
//! | `knn` | the KNN baseline: the fallback without libtorch |
//! | `gp` | the Gaussian-process baseline |
//! | `vae` | the shipped VAE-UNet for this fleet; an error if it is missing |
//! | `path/to/model.safetensors` | that VAE-UNet weights file |
//!
//! The fleet is described by whether it has drones and by the drones' noise filter
//! ([`shipped_model`] picks the file from them).
use std::path::{Path, PathBuf};

use crate::{shipped_model, shipped_model_path, Estimator, EstimatorKind, EstimatorParams};

/// The names `estimator` takes besides a `.safetensors` path.
pub const ESTIMATOR_NAMES: [&str; 5] = ["auto", "miopic", "knn", "gp", "vae"];

/// What the fleet looks like, for `auto` and `vae`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FleetInfo {
    /// Whether the fleet has at least one drone.
    pub has_drones: bool,
    /// The drones' noise filter (`nonoise`, `mean`, `fisheye`).
    pub noise: String,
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
    /// `vae` for a drone noise filter that has no shipped model.
    #[error("parameter `estimator`: no shipped VAE-UNet model for drone noise `{0}` (shipped: nonoise, mean, fisheye); set `estimator` to a .safetensors path, or use `estimator: knn`")]
    NoShippedModel(String),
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

/// Whether `s` is a valid `estimator` value (a name of [`ESTIMATOR_NAMES`] or a
/// `.safetensors` path).
pub fn is_valid_name(s: &str) -> bool {
    ESTIMATOR_NAMES.contains(&s) || EstimatorKind::parse(s).is_ok()
}

/// Picks the estimator for `params` and `fleet`, with the `vae` feature of this build.
///
/// # Errors
/// See [`SelectError`].
pub fn choose(params: &EstimatorParams, fleet: &FleetInfo) -> Result<Choice, SelectError> {
    choose_with(params, fleet, cfg!(feature = "vae"))
}

/// [`choose`] as if the build had (`vae`) or lacked the `vae` feature.
///
/// # Errors
/// See [`SelectError`].
pub fn choose_with(
    params: &EstimatorParams,
    fleet: &FleetInfo,
    vae: bool,
) -> Result<Choice, SelectError> {
    let dir = Path::new(&params.models_dir);
    let shipped = || {
        shipped_model_path(dir, fleet.has_drones, &fleet.noise)
            .ok_or_else(|| SelectError::NoShippedModel(fleet.noise.clone()))
    };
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
    match params.estimator.as_str() {
        "auto" => {
            let why = if !vae {
                "this build lacks the `vae` feature".to_owned()
            } else {
                match shipped_model(fleet.has_drones, &fleet.noise) {
                    None => format!("no shipped model for drone noise `{}`", fleet.noise),
                    Some(f) => {
                        let path = dir.join(f);
                        if path.is_file() {
                            return Ok(plain(EstimatorKind::Vae(path)));
                        }
                        format!("the shipped model `{}` is missing", path.display())
                    }
                }
            };
            Ok(Choice {
                kind: EstimatorKind::Miopic,
                fallback: Some(format!(
                    "estimator `auto`: {why}; publishing the miopic map (set `estimator: knn` for the KNN baseline)"
                )),
            })
        }
        "vae" => model(shipped()?, "vae"),
        other => match EstimatorKind::parse(other) {
            Ok(EstimatorKind::Vae(path)) => model(path, other),
            Ok(kind) => Ok(plain(kind)),
            Err(_) => Err(SelectError::Unknown(other.to_owned())),
        },
    }
}

/// Picks and builds the estimator (see [`choose`]); returns it and the `auto` fallback
/// warning, if any.
///
/// # Errors
/// See [`SelectError`]; a file that fails to load is [`SelectError::Corrupt`].
pub fn build(
    params: &EstimatorParams,
    fleet: &FleetInfo,
) -> Result<(Box<dyn Estimator>, Option<String>), SelectError> {
    let choice = choose(params, fleet)?;
    let est = choice
        .kind
        .build(params.keep_measured, params.symmetries)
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
    use hetpatrol_params::Validate;

    fn params(estimator: &str, models_dir: &str) -> EstimatorParams {
        EstimatorParams {
            estimator: estimator.to_owned(),
            models_dir: models_dir.to_owned(),
            ..EstimatorParams::default()
        }
    }

    fn fleet(has_drones: bool, noise: &str) -> FleetInfo {
        FleetInfo {
            has_drones,
            noise: noise.to_owned(),
        }
    }

    #[test]
    fn defaults_are_auto_and_models() {
        let p = EstimatorParams::default();
        assert_eq!(p.estimator, "auto");
        assert_eq!(p.models_dir, "models");
        assert!(p.validate().is_ok());
    }

    #[test]
    fn validation_accepts_the_names_and_paths_and_rejects_the_rest() {
        for ok in [
            "auto",
            "miopic",
            "knn",
            "gp",
            "vae",
            "/x/y.safetensors",
            "m.safetensors",
        ] {
            assert!(params(ok, "models").validate().is_ok(), "{ok}");
        }
        for bad in ["", "KNN", "vae-unet", "/x/y.pt", "models/"] {
            let e = params(bad, "models").validate().unwrap_err();
            assert!(e.to_string().contains("estimator"), "{bad}: {e}");
        }
    }

    #[test]
    fn plain_names_choose_their_estimator() {
        let f = fleet(true, "nonoise");
        for (name, kind) in [
            ("miopic", EstimatorKind::Miopic),
            ("knn", EstimatorKind::Knn),
            ("gp", EstimatorKind::Gp),
        ] {
            for vae in [false, true] {
                let c = choose_with(&params(name, "models"), &f, vae).unwrap();
                assert_eq!(c.kind, kind);
                assert_eq!(c.fallback, None);
            }
        }
        let (e, warn) = build(&params("knn", "models"), &f).unwrap();
        assert_eq!(e.name(), "knn+measured");
        assert!(warn.is_none());
        let raw = EstimatorParams {
            keep_measured: false,
            ..params("knn", "models")
        };
        assert_eq!(build(&raw, &f).unwrap().0.name(), "knn");
        let (e, _) = build(&params("miopic", "models"), &f).unwrap();
        assert_eq!(e.name(), "miopic", "the miopic map is never wrapped");
    }

    #[test]
    fn auto_falls_back_to_miopic_saying_why() {
        let dir = std::env::temp_dir().join(format!("hetpatrol-select-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let d = dir.display().to_string();
        let c = choose_with(&params("auto", &d), &fleet(true, "nonoise"), false).unwrap();
        assert_eq!(c.kind, EstimatorKind::Miopic);
        assert!(c.fallback.unwrap().contains("`vae` feature"));
        let c = choose_with(&params("auto", &d), &fleet(true, "nonoise"), true).unwrap();
        assert_eq!(c.kind, EstimatorKind::Miopic);
        assert!(c.fallback.unwrap().contains("nonoise.safetensors"));
        let c = choose_with(&params("auto", &d), &fleet(true, "weird"), true).unwrap();
        assert!(c.fallback.unwrap().contains("weird"));
        // With the file there (its contents are only read when built), auto picks it.
        std::fs::write(dir.join("nodrone.safetensors"), b"not a model").unwrap();
        let c = choose_with(&params("auto", &d), &fleet(false, "fisheye"), true).unwrap();
        assert_eq!(c.kind, EstimatorKind::Vae(dir.join("nodrone.safetensors")));
        assert_eq!(c.fallback, None);
        let c = choose_with(&params("auto", &d), &fleet(false, "fisheye"), false).unwrap();
        assert_eq!(c.kind, EstimatorKind::Miopic);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn vae_and_paths_are_errors_naming_the_file_and_the_fix() {
        let f = fleet(true, "mean");
        let e = choose_with(
            &params("/nonexistent/model.safetensors", "models"),
            &f,
            true,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("/nonexistent/model.safetensors"), "{e}");
        assert!(e.contains("not found") && e.contains("knn"), "{e}");
        let e = choose_with(
            &params("/nonexistent/model.safetensors", "models"),
            &f,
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
        let e = choose_with(&params("vae", "/nonexistent"), &f, true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/mean.safetensors"), "{e}");
        let e = choose_with(&params("vae", "/nonexistent"), &fleet(true, "odd"), true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("odd") && e.contains("knn"), "{e}");
        let e = choose_with(&params("vae", "/nonexistent"), &f, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`vae` feature"), "{e}");
        // And through `build`, whatever this build has.
        let e = build(&params("/nonexistent/model.safetensors", "models"), &f)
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
        let e = build(
            &params(&path.display().to_string(), "models"),
            &fleet(true, "nonoise"),
        )
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains(&path.display().to_string()), "{e}");
        assert!(e.contains("knn"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
