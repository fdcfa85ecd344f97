//! The VAE-UNet estimator in tch (feature `vae`; SYSTEM.md §6).
//!
//! # Sections
//!
//! * [`model`] — [`VaeUnet`]: UNet backbone, prior/posterior latent encoders with global
//!   average pooling (any grid of at least [`model::MIN_SIDE`] cells a side), `imagine(N)`.
//! * [`loss`] — masked MSE, KL for log σ² heads, the VGG-16-bn perceptual term.
//! * [`VaeEstimator`] — a trained model behind the crate's [`Estimator`]
//!   trait, loaded from a safetensors file whose scale is read from the weights themselves,
//!   its estimate averaged over the grid's [`Symmetries`] (by default all eight).
//!
//! # When to use
//!
//! The VAE-UNet is the estimator the thesis's planners rely on: it fills the unvisited
//! lake from sparse samples. Without libtorch, build without the feature and use
//! [`Knn`](crate::Knn) (`--estimator knn`).
//!
//! ```no_run
//! use hetpatrol_estimator::vae::VaeEstimator;
//! let est = VaeEstimator::load(std::path::Path::new("models/nonoise.safetensors"))?;
//! # Ok::<(), hetpatrol_estimator::vae::VaeError>(())
//! ```
pub mod loss;
pub mod model;

use std::path::{Path, PathBuf};

pub use loss::{kl_divergence, masked_mse, vae_loss, LossTerms, LossWeights, Vgg16Features};
pub use model::{
    trainable_parameters, Gaussian, Imagined, ModelConfig, VaeOutput, VaeUnet, FRESHNESS_TIME_S,
};
/// The tch version this module is built with, re-exported so dependents need no own dep.
pub use tch;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::{nn, Device, Kind, Tensor};

use crate::{Estimate, EstimateError, Estimator, Observations, Staleness, Symmetries};
use hetpatrol_grid::GridMap;

/// Errors of the VAE estimator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VaeError {
    /// The scale does not divide 64.
    #[error("model scale {0} must be one of 1, 2, 4, 8, 16, 32, 64")]
    Scale(i64),
    /// A weights file is missing, unreadable or does not fit the network.
    #[error("weights file {path}: {why}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The grid is too small for the backbone.
    #[error("grid {rows}×{cols} is too small: the VAE-UNet needs at least 16 cells a side")]
    GridTooSmall {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
}

/// Reads the model's configuration from its weights: the first conv has `64 / scale`
/// filters and takes 2 inputs, or 3 with the freshness channel.
pub fn scale_of(path: &Path) -> Result<ModelConfig, VaeError> {
    let err = |why: String| VaeError::Weights {
        path: path.to_owned(),
        why,
    };
    if !path.exists() {
        return Err(err("no such file".into()));
    }
    let named = Tensor::read_safetensors(path)
        .map_err(|e| err(format!("not a readable safetensors file ({e})")))?;
    let first = named
        .iter()
        .find(|(n, _)| n == "inc.double_conv.0.weight")
        .ok_or_else(|| err("no tensor inc.double_conv.0.weight: not a VAE-UNet".into()))?;
    let (base, inputs) = match first.1.size()[..] {
        [b, i, _, _] => (b, i),
        ref s => return Err(err(format!("first conv has shape {s:?}"))),
    };
    if base == 0 || 64 % base != 0 {
        return Err(err(format!("first conv has {base} filters")));
    }
    let freshness = match inputs {
        2 => false,
        3 => true,
        n => {
            return Err(err(format!(
                "first conv takes {n} inputs; a VAE-UNet takes 2 (visited, miopic) or 3 (and freshness)"
            )))
        }
    };
    Ok(ModelConfig::new(64 / base)?.with_freshness(freshness))
}

/// A network with its variables.
#[derive(Debug)]
pub struct Network {
    /// The variables (weights and BN statistics).
    pub vs: nn::VarStore,
    /// The network.
    pub net: VaeUnet,
}

impl Network {
    /// A freshly initialised network.
    pub fn new(cfg: &ModelConfig, device: Device) -> Network {
        let vs = nn::VarStore::new(device);
        let net = VaeUnet::new(&vs.root(), cfg);
        Network { vs, net }
    }

    /// Loads a network saved with [`Network::save`], reading its scale from the file.
    pub fn load(path: &Path, device: Device) -> Result<Network, VaeError> {
        let cfg = scale_of(path)?;
        let mut n = Network::new(&cfg, device);
        n.vs.load(path).map_err(|e| VaeError::Weights {
            path: path.to_owned(),
            why: format!(
                "does not fit a scale-{} VAE-UNet with {} inputs ({e})",
                cfg.scale,
                cfg.inputs()
            ),
        })?;
        Ok(n)
    }

    /// A network of configuration `cfg` started from the weights in `path`, which may lack
    /// the freshness channel `cfg` has: that channel's input weights start at zero, so the
    /// new network computes exactly what the file's model computed until training teaches
    /// it to read the channel (an age-aware model fine-tuned from a static one).
    pub fn widened_from(
        path: &Path,
        cfg: &ModelConfig,
        device: Device,
    ) -> Result<Network, VaeError> {
        let err = |why: String| VaeError::Weights {
            path: path.to_owned(),
            why,
        };
        let from = scale_of(path)?;
        if from.scale != cfg.scale || (from.freshness && !cfg.freshness) {
            return Err(err(format!(
                "a scale-{} model with {} inputs cannot start a scale-{} model with {} inputs",
                from.scale,
                from.inputs(),
                cfg.scale,
                cfg.inputs()
            )));
        }
        let named: std::collections::HashMap<String, Tensor> = Tensor::read_safetensors(path)
            .map_err(|e| err(format!("not a readable safetensors file ({e})")))?
            .into_iter()
            .collect();
        let n = Network::new(cfg, device);
        // The old input channels of each first conv, and where they go in the new one: the
        // observations keep their places, freshness comes after them, and the posterior's
        // truth channel moves one on.
        let old = from.inputs();
        let remap: &[(&str, &[(i64, i64)])] = &[
            ("inc.double_conv.0.weight", &[(0, 0), (1, 1)]),
            ("prior_encoder.encoder.0.weight", &[(0, 0), (1, 1)]),
            (
                "posterior_encoder.encoder.0.weight",
                &[(0, 0), (1, 1), (old, cfg.inputs())],
            ),
        ];
        tch::no_grad(|| -> Result<(), VaeError> {
            for (name, mut var) in n.vs.variables() {
                if name == "freshness_time_s" && !named.contains_key(&name) {
                    continue;
                }
                let src = named
                    .get(&name)
                    .ok_or_else(|| err(format!("has no tensor {name}")))?;
                if src.size() == var.size() {
                    var.copy_(src);
                    continue;
                }
                let moves = remap
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, m)| *m)
                    .ok_or_else(|| {
                        err(format!(
                            "tensor {name} has shape {:?}, the network {:?}",
                            src.size(),
                            var.size()
                        ))
                    })?;
                let _ = var.zero_();
                for &(a, b) in moves {
                    var.narrow(1, b, 1).copy_(&src.narrow(1, a, 1));
                }
            }
            Ok(())
        })?;
        Ok(n)
    }

    /// Saves every variable (safetensors when the extension is `.safetensors`).
    pub fn save(&self, path: &Path) -> Result<(), VaeError> {
        self.vs.save(path).map_err(|e| VaeError::Weights {
            path: path.to_owned(),
            why: e.to_string(),
        })
    }
}

/// How a network's inputs are built from observations: its configuration and the
/// freshness time constant its weights hold. Training and the estimator both build their
/// inputs here, so the two cannot drift apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputEncoding {
    /// The network's configuration (whether it reads freshness).
    pub cfg: ModelConfig,
    /// The time constant of its freshness channel, seconds.
    pub freshness_time_s: f64,
}

impl InputEncoding {
    /// The encoding `net` was trained with.
    pub fn of(net: &VaeUnet) -> InputEncoding {
        InputEncoding {
            cfg: net.config(),
            freshness_time_s: net.freshness_time_s().unwrap_or(model::FRESHNESS_TIME_S),
        }
    }

    /// The input channels of `obs`, row-major, channel after channel: the visited mask
    /// (0/1), the miopic map and, for an age-aware model, the freshness with the time
    /// constant `staleness` gives. On a lake that does not change ([`Staleness::Never`]) no
    /// measurement grows stale, so the time constant is infinite and every measured cell
    /// reads 1; training feeds static truths the same way, so that a fresh value means a
    /// reliable one.
    pub fn channels(&self, obs: &Observations, staleness: Staleness) -> Vec<f32> {
        let (h, w) = obs.shape();
        let mut data = Vec::with_capacity(self.cfg.inputs() as usize * h * w);
        data.extend(
            obs.visited()
                .as_slice()
                .iter()
                .map(|&v| f32::from(u8::from(v))),
        );
        data.extend_from_slice(obs.miopic());
        if self.cfg.freshness {
            let mut f = Vec::new();
            obs.freshness(staleness.time_constant_s(self.freshness_time_s), &mut f);
            data.extend_from_slice(&f);
        }
        data
    }
}

/// The input tensor `(1, C, H, W)` of `obs` for `net`, its values' age read as `staleness`
/// says ([`InputEncoding::channels`]).
pub fn input_tensor(obs: &Observations, net: &VaeUnet, staleness: Staleness) -> Tensor {
    let (h, w) = obs.shape();
    let enc = InputEncoding::of(net);
    Tensor::from_slice(&enc.channels(obs, staleness)).view([
        1,
        enc.cfg.inputs(),
        h as i64,
        w as i64,
    ])
}

/// The water mask `(1, 1, H, W)` as 0/1 floats.
pub fn mask_tensor(map: &GridMap) -> Tensor {
    let (h, w) = map.shape();
    let m: Vec<f32> = map
        .water_mask()
        .iter()
        .map(|&v| f32::from(u8::from(v)))
        .collect();
    Tensor::from_slice(&m).view([1, 1, h as i64, w as i64])
}

/// A trained VAE-UNet as an [`Estimator`]: `imagine(samples)` on CPU of the observations
/// and of their mirror images and transposes ([`Symmetries`]), in batches of four, mapped
/// back and averaged.
#[derive(Debug)]
pub struct VaeEstimator {
    network: Network,
    /// Prior samples per estimate (the thesis uses 10).
    pub samples: i64,
    /// Grid symmetries the estimate is averaged over.
    pub symmetries: Symmetries,
    /// How fast the lake's truth changes: what an age-aware model is told of each value's
    /// age (see [`InputEncoding::channels`]). Ignored by a two-input model.
    pub staleness: Staleness,
    name: String,
    /// The last map's water mask and its tensor: rebuilt when the lake changes, not only
    /// its shape (two lakes of one size differ).
    mask: Option<(Vec<bool>, Tensor)>,
    /// The prior noise ε of each input shape, drawn once (see [`VaeEstimator::noise`]).
    noise: Vec<(Vec<i64>, Tensor)>,
}

impl VaeEstimator {
    /// Loads a model from a safetensors file (a missing or corrupt file is an error naming it).
    pub fn load(path: &Path) -> Result<VaeEstimator, VaeError> {
        let network = Network::load(path, Device::Cpu)?;
        Ok(VaeEstimator {
            network,
            samples: 10,
            symmetries: Symmetries::default(),
            staleness: Staleness::Never,
            name: format!("vae:{}", path.display()),
            mask: None,
            noise: Vec::new(),
        })
    }

    /// Wraps a network (e.g. one being trained).
    pub fn from_network(network: Network, name: &str) -> VaeEstimator {
        VaeEstimator {
            network,
            samples: 10,
            symmetries: Symmetries::default(),
            staleness: Staleness::Never,
            name: name.to_owned(),
            mask: None,
            noise: Vec::new(),
        }
    }

    /// The prior noise ε of shape `(n, B, latent, H, W)`: standard normal values drawn once
    /// per shape from a fixed seed, then reused. Each estimate is still a Monte Carlo mean
    /// over `n` prior samples, but a pure function of the observations: the same inputs give
    /// the same estimate in every process and every run (the headless bus and the node agree
    /// bit for bit, and a recorded mission replays exactly), and no draw touches libtorch's
    /// global generator, which other threads share.
    fn noise(&mut self, shape: [i64; 5]) -> Tensor {
        if let Some((_, t)) = self.noise.iter().find(|(s, _)| s.as_slice() == shape) {
            return t.shallow_clone();
        }
        let len: i64 = shape.iter().product();
        let mut rng =
            ChaCha8Rng::seed_from_u64(hetpatrol_grid::stream_seed(0, "vae-prior-noise", 0));
        let mut values = Vec::with_capacity(len as usize);
        while (values.len() as i64) < len {
            // Box–Muller: two uniforms in (0, 1] give two independent normals.
            let u1 = 1.0 - rng.gen::<f64>();
            let u2 = rng.gen::<f64>();
            let r = (-2.0 * u1.ln()).sqrt();
            let a = std::f64::consts::TAU * u2;
            values.push((r * a.cos()) as f32);
            values.push((r * a.sin()) as f32);
        }
        values.truncate(len as usize);
        let t = Tensor::from_slice(&values)
            .view(shape)
            .to_device(self.network.vs.device());
        self.noise.push((shape.to_vec(), t.shallow_clone()));
        t
    }

    /// The network.
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// Mean and standard deviation for `obs` on `map`.
    pub fn imagine(&mut self, obs: &Observations, map: &GridMap) -> Result<Imagined, VaeError> {
        let (h, w) = map.shape();
        if (h as i64) < model::MIN_SIDE || (w as i64) < model::MIN_SIDE {
            return Err(VaeError::GridTooSmall { rows: h, cols: w });
        }
        let mask = match &self.mask {
            Some((water, m)) if water.as_slice() == map.water_mask() => m.shallow_clone(),
            _ => {
                let m = mask_tensor(map);
                self.mask = Some((map.water_mask().to_vec(), m.shallow_clone()));
                m
            }
        };
        let device = self.network.vs.device();
        let x = input_tensor(obs, &self.network.net, self.staleness).to_device(device);
        let mask = mask.to_device(device);
        let (n, c) = (self.samples, self.network.net.latent_channels());
        let (h, w) = (h as i64, w as i64);
        Ok(match self.symmetries {
            Symmetries::None => {
                let eps = self.noise([n, 1, c, h, w]);
                self.network.net.imagine_with(&x, &mask, &eps)
            }
            Symmetries::Flips => {
                let eps = self.noise([n, 4, c, h, w]);
                let (means, vars) = self.imagine_mirrors(&x, &mask, &eps);
                combine(&means, &vars)
            }
            Symmetries::Dihedral => {
                let eps = self.noise([n, 4, c, h, w]);
                let (means, vars) = self.imagine_mirrors(&x, &mask, &eps);
                let eps_t = self.noise([n, 4, c, w, h]);
                let (t_means, t_vars) =
                    self.imagine_mirrors(&x.transpose(2, 3), &mask.transpose(2, 3), &eps_t);
                combine(
                    &Tensor::cat(&[means, t_means.transpose(2, 3)], 0),
                    &Tensor::cat(&[vars, t_vars.transpose(2, 3)], 0),
                )
            }
        })
    }

    /// Means and variances `(4, 1, H, W)` of `x` and its three mirror images, mirrored
    /// back: one batch of four through the network.
    fn imagine_mirrors(&self, x: &Tensor, mask: &Tensor, eps: &Tensor) -> (Tensor, Tensor) {
        let im = self.network.net.imagine_with(
            &with_mirrors(x).contiguous(),
            &with_mirrors(mask).contiguous(),
            eps,
        );
        (unmirror(&im.mean), unmirror(&im.std.square()))
    }
}

/// The dimensions of `(B, C, H, W)` each mirror image flips: columns (left-right), rows
/// (up-down), both (a half turn).
const MIRRORS: [&[i64]; 3] = [&[3], &[2], &[2, 3]];

/// `t` (batch 1) followed by its three [`MIRRORS`]: batch 4.
fn with_mirrors(t: &Tensor) -> Tensor {
    let mut all = vec![t.shallow_clone()];
    all.extend(MIRRORS.iter().map(|d| t.flip(*d)));
    Tensor::cat(&all, 0)
}

/// The inverse of [`with_mirrors`] applied to each item of a batch of 4 (each mirror is its
/// own inverse), so every item lines up with the original grid.
fn unmirror(t: &Tensor) -> Tensor {
    let mut all = vec![t.narrow(0, 0, 1)];
    all.extend(
        MIRRORS
            .iter()
            .zip(1..)
            .map(|(d, i)| t.narrow(0, i, 1).flip(*d)),
    );
    Tensor::cat(&all, 0)
}

/// One estimate from the symmetric ones, `(K, 1, H, W)` means and variances: the mean of
/// the means, and the standard deviation of the mixture (mean variance plus the variance
/// between the means).
fn combine(means: &Tensor, vars: &Tensor) -> Imagined {
    let mean = means.mean_dim(0i64, true, Kind::Float);
    let spread = (means - &mean).square().mean_dim(0i64, true, Kind::Float);
    let var = vars.mean_dim(0i64, true, Kind::Float) + spread;
    Imagined {
        mean,
        std: var.sqrt(),
    }
}

fn to_vec(t: &Tensor) -> Vec<f32> {
    let t = t
        .to_kind(Kind::Float)
        .to_device(Device::Cpu)
        .contiguous()
        .view([-1]);
    Vec::<f32>::try_from(&t).unwrap_or_default()
}

impl Estimator for VaeEstimator {
    fn name(&self) -> &str {
        &self.name
    }

    fn estimate(&mut self, obs: &Observations, map: &GridMap) -> Result<Estimate, EstimateError> {
        let im = self
            .imagine(obs, map)
            .map_err(|e| EstimateError::Model(e.to_string()))?;
        Ok(Estimate {
            mean: to_vec(&im.mean),
            std: Some(to_vec(&im.std)),
        })
    }
}

#[cfg(test)]
mod tests;
