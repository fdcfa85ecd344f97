//! The VAE-UNet network (SYSTEM.md §6, thesis §1.2.2).
//!
//! Backbone names follow the reference network's attribute names (`inc.double_conv.0`,
//! `down1.maxpool_conv.1.double_conv.3`, `up1.up`, `up1.conv.double_conv.0`, `outc.conv`), so
//! a checkpoint maps name for name onto the backbone's state dict.
use tch::nn::{self, Module, ModuleT};
use tch::{Kind, Tensor};

use super::VaeError;

/// Network size. `scale` divides the reference UNet's channel counts by `scale / 2`... more
/// exactly: level `k` has `64 / scale · 2^k` channels, so scale 2 is the thesis network
/// (32-64-128-256-512, 7,966,369 trainable parameters) and scale 8 is 8-16-32-64-128.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ModelConfig {
    /// Channel divisor: 1, 2, 4, 8, 16, 32 or 64.
    pub scale: i64,
    /// A third input channel says how recent each cell's value is
    /// ([`Observations::freshness`](crate::Observations::freshness) at
    /// [`FRESHNESS_TIME_S`]): the age-aware model for lakes that change. The thesis's
    /// network has two inputs (visited mask, miopic map).
    #[serde(default)]
    pub freshness: bool,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            scale: 2,
            freshness: false,
        }
    }
}

/// The time constant of the freshness channel, seconds: `exp(−age / 1800 s)`. Half an hour
/// is some ten fleet events, about as long as a drifting Shekel peak stays where it was
/// measured; a sample an hour and a half old reads 0.05. A model stores the value it was
/// trained with (tensor `freshness_time_s`), and that value is what it is fed with.
pub const FRESHNESS_TIME_S: f64 = 1800.0;

impl ModelConfig {
    /// Checks the scale.
    pub fn new(scale: i64) -> Result<ModelConfig, VaeError> {
        if !(1..=64).contains(&scale) || 64 % scale != 0 {
            return Err(VaeError::Scale(scale));
        }
        Ok(ModelConfig {
            scale,
            freshness: false,
        })
    }

    /// This configuration with (or without) the freshness channel.
    pub fn with_freshness(self, freshness: bool) -> ModelConfig {
        ModelConfig { freshness, ..self }
    }

    /// Observation channels the network takes: 2, or 3 with freshness.
    pub fn inputs(&self) -> i64 {
        if self.freshness {
            3
        } else {
            2
        }
    }

    /// Channels of the first level (and of the latent).
    pub fn base(&self) -> i64 {
        64 / self.scale
    }
}

/// The smallest grid side the backbone accepts: four floor max-pools must leave one cell.
pub const MIN_SIDE: i64 = 16;

/// Initial bias of the log σ² heads (σ = e^{-3} ≈ 0.05).
pub const LOGVAR_INIT: f64 = -6.0;

/// Conv3×3 → BN → LeakyReLU, twice (reference `DoubleConv`).
#[derive(Debug)]
struct DoubleConv {
    c1: nn::Conv2D,
    b1: nn::BatchNorm,
    c2: nn::Conv2D,
    b2: nn::BatchNorm,
}

impl DoubleConv {
    fn new(p: &nn::Path, i: i64, o: i64) -> DoubleConv {
        let p = p / "double_conv";
        let cfg = nn::ConvConfig {
            padding: 1,
            bias: false,
            ..Default::default()
        };
        DoubleConv {
            c1: nn::conv2d(&p / "0", i, o, 3, cfg),
            b1: nn::batch_norm2d(&p / "1", o, Default::default()),
            c2: nn::conv2d(&p / "3", o, o, 3, cfg),
            b2: nn::batch_norm2d(&p / "4", o, Default::default()),
        }
    }

    fn forward_t(&self, xs: &Tensor, train: bool) -> Tensor {
        let x = self.b1.forward_t(&self.c1.forward(xs), train).leaky_relu();
        self.b2.forward_t(&self.c2.forward(&x), train).leaky_relu()
    }
}

/// Transposed conv ×2, zero-pad to the skip's size, concat `[skip, up]`, DoubleConv.
#[derive(Debug)]
struct Up {
    up: nn::ConvTranspose2D,
    conv: DoubleConv,
}

impl Up {
    fn new(p: &nn::Path, i: i64, o: i64) -> Up {
        let cfg = nn::ConvTransposeConfig {
            stride: 2,
            ..Default::default()
        };
        Up {
            up: nn::conv_transpose2d(p / "up", i, i / 2, 2, cfg),
            conv: DoubleConv::new(&(p / "conv"), i, o),
        }
    }

    fn forward_t(&self, xs: &Tensor, skip: &Tensor, train: bool) -> Tensor {
        let x = self.up.forward(xs);
        let (dy, dx) = (skip.size()[2] - x.size()[2], skip.size()[3] - x.size()[3]);
        // Floor pooling makes the upsampled map at most one cell short per side; pad as the
        // reference does (left = d/2, right = d − d/2).
        let x = x.constant_pad_nd([dx / 2, dx - dx / 2, dy / 2, dy - dy / 2]);
        self.conv.forward_t(&Tensor::cat(&[skip, &x], 1), train)
    }
}

/// A diagonal Gaussian per latent channel: mean and log-variance, each `(B, latent)`.
#[derive(Debug)]
pub struct Gaussian {
    /// Mean μ.
    pub mu: Tensor,
    /// log σ².
    pub logvar: Tensor,
}

impl Gaussian {
    /// `n` samples broadcast over the pixels: `z = μ + σ·ε`, ε ~ N(0,1) per pixel,
    /// shaped `(n·B, latent, h, w)` (sample-major).
    pub fn sample(&self, n: i64, h: i64, w: i64) -> Tensor {
        let (b, c) = (self.mu.size()[0], self.mu.size()[1]);
        let eps = Tensor::randn([n, b, c, h, w], (Kind::Float, self.mu.device()));
        self.sample_with(&eps)
    }

    /// `z = μ + σ·ε` for a given `ε` of shape `(n, B, latent, h, w)`, shaped `(n·B, latent,
    /// h, w)`.
    pub fn sample_with(&self, eps: &Tensor) -> Tensor {
        let s = eps.size();
        let (n, b, c, h, w) = (s[0], s[1], s[2], s[3], s[4]);
        let mu = self.mu.view([1, b, c, 1, 1]);
        let sigma = (&self.logvar * 0.5).exp().view([1, b, c, 1, 1]);
        (mu + sigma * eps).view([n * b, c, h, w])
    }

    /// Latent channels.
    pub fn channels(&self) -> i64 {
        self.mu.size()[1]
    }
}

/// Prior / posterior encoder: three (Conv3×3 s2 → BN → LeakyReLU → MaxPool2), global average
/// pooling (so any grid size works), then linear μ and log σ² heads.
#[derive(Debug)]
struct LatentEncoder {
    convs: Vec<(nn::Conv2D, nn::BatchNorm)>,
    mu: nn::Linear,
    logvar: nn::Linear,
}

impl LatentEncoder {
    fn new(p: &nn::Path, input: i64, base: i64) -> LatentEncoder {
        let cfg = nn::ConvConfig {
            stride: 2,
            padding: 1,
            ..Default::default()
        };
        let widths = [base, 2 * base, 4 * base];
        let mut convs = Vec::new();
        let mut i = input;
        for (k, &o) in widths.iter().enumerate() {
            // Sequential indices as in the reference: conv, BN, LReLU, MaxPool per stage.
            convs.push((
                nn::conv2d(p / "encoder" / (4 * k), i, o, 3, cfg),
                nn::batch_norm2d(p / "encoder" / (4 * k + 1), o, Default::default()),
            ));
            i = o;
        }
        let mut logvar = nn::linear(p / "logvar", 4 * base, base, Default::default());
        if let Some(b) = logvar.bs.as_mut() {
            // Start with small latent noise (σ = e^{-3}). With the default init σ ≈ 1, the
            // per-pixel noise drowns the backbone's features, and Adam moves the bias only
            // ~lr per step, so a short (CPU) training stays noise-limited for thousands of
            // steps. The KL term compares posterior with prior, so it does not pull σ back up.
            tch::no_grad(|| {
                let _ = b.fill_(LOGVAR_INIT);
            });
        }
        // μ starts at zero too: prior and posterior then agree (KL = 0) and the latent
        // carries only what training gives it. With a random μ head the two encoders start
        // far apart, the KL term dominates the first thousand steps, and the backbone learns
        // against a latent offset that the prior cannot reproduce at inference.
        let zero = nn::LinearConfig {
            ws_init: nn::Init::Const(0.0),
            bs_init: Some(nn::Init::Const(0.0)),
            bias: true,
        };
        LatentEncoder {
            convs,
            mu: nn::linear(p / "mu", 4 * base, base, zero),
            logvar,
        }
    }

    fn forward_t(&self, xs: &Tensor, train: bool) -> Gaussian {
        let mut x = xs.shallow_clone();
        for (conv, bn) in &self.convs {
            // ceil_mode keeps one cell where the map is already 1 wide (small grids).
            x = bn
                .forward_t(&conv.forward(&x), train)
                .leaky_relu()
                .max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], true);
        }
        let x = x.mean_dim([2i64, 3].as_slice(), false, Kind::Float);
        Gaussian {
            mu: self.mu.forward(&x),
            logvar: self.logvar.forward(&x),
        }
    }
}

/// What [`VaeUnet::forward_t`] returns.
#[derive(Debug)]
pub struct VaeOutput {
    /// The estimate `(B, 1, H, W)` in [0, 1], zero on land: from one posterior sample when
    /// the ground truth was given, else from one prior sample.
    pub prediction: Tensor,
    /// The prior `p(z | observations)`.
    pub prior: Gaussian,
    /// The posterior `q(z | observations, truth)`, when the truth was given.
    pub posterior: Option<Gaussian>,
}

/// Mean and standard deviation of [`VaeUnet::imagine`], each `(B, 1, H, W)`.
#[derive(Debug)]
pub struct Imagined {
    /// Mean over the prior samples.
    pub mean: Tensor,
    /// Unbiased standard deviation over the prior samples.
    pub std: Tensor,
}

/// The VAE-UNet: a UNet backbone whose last features get a latent sample added before the
/// 1×1 output conv; a prior encoder of the observations and a posterior encoder of
/// observations + truth (SYSTEM.md §6).
#[derive(Debug)]
pub struct VaeUnet {
    cfg: ModelConfig,
    inc: DoubleConv,
    downs: Vec<DoubleConv>,
    ups: Vec<Up>,
    outc: nn::Conv2D,
    prior: LatentEncoder,
    posterior: LatentEncoder,
    /// The freshness time constant the model was trained with (not trained itself).
    freshness_time_s: Option<Tensor>,
}

impl VaeUnet {
    /// Builds the network under `p`.
    pub fn new(p: &nn::Path, cfg: &ModelConfig) -> VaeUnet {
        let b = cfg.base();
        let ch = [b, 2 * b, 4 * b, 8 * b, 16 * b];
        let downs = (1..5)
            .map(|k| {
                DoubleConv::new(
                    &(p / format!("down{k}") / "maxpool_conv" / 1),
                    ch[k - 1],
                    ch[k],
                )
            })
            .collect();
        let ups = (1..5)
            .map(|k| Up::new(&(p / format!("up{k}")), ch[5 - k], ch[4 - k]))
            .collect();
        let inputs = cfg.inputs();
        let freshness_time_s = cfg.freshness.then(|| {
            let t = p.zeros_no_train("freshness_time_s", &[1]);
            tch::no_grad(|| {
                let _ = t.shallow_clone().fill_(FRESHNESS_TIME_S);
            });
            t
        });
        VaeUnet {
            cfg: *cfg,
            inc: DoubleConv::new(&(p / "inc"), inputs, b),
            downs,
            ups,
            outc: nn::conv2d(p / "outc" / "conv", b, 1, 1, Default::default()),
            prior: LatentEncoder::new(&(p / "prior_encoder"), inputs, b),
            posterior: LatentEncoder::new(&(p / "posterior_encoder"), inputs + 1, b),
            freshness_time_s,
        }
    }

    /// The configuration.
    pub fn config(&self) -> ModelConfig {
        self.cfg
    }

    /// The freshness channel's time constant in seconds (the value in the weights), for a
    /// model with that channel.
    pub fn freshness_time_s(&self) -> Option<f64> {
        self.freshness_time_s.as_ref().map(|t| t.double_value(&[0]))
    }

    /// UNet features before the output conv, `(B, base, H, W)`.
    fn features(&self, obs: &Tensor, train: bool) -> Tensor {
        let mut skips = vec![self.inc.forward_t(obs, train)];
        for d in &self.downs {
            let last = skips.last().expect("inc output is always there");
            skips.push(d.forward_t(&last.max_pool2d_default(2), train));
        }
        let mut x = skips.pop().expect("five levels");
        for up in &self.ups {
            let skip = skips.pop().expect("one skip per up");
            x = up.forward_t(&x, &skip, train);
        }
        x
    }

    fn head(&self, features: &Tensor, z: &Tensor, mask: &Tensor) -> Tensor {
        self.outc.forward(&(features + z)).sigmoid() * mask
    }

    /// Forward pass. `obs` is `(B, 2, H, W)` (visited mask, miopic map; a third channel,
    /// freshness, for a model with it), `mask` the water
    /// mask broadcastable to `(B, 1, H, W)`, `truth` the ground truth `(B, 1, H, W)` when
    /// training (the prediction then uses a posterior sample).
    pub fn forward_t(
        &self,
        obs: &Tensor,
        truth: Option<&Tensor>,
        mask: &Tensor,
        train: bool,
    ) -> VaeOutput {
        let (h, w) = (obs.size()[2], obs.size()[3]);
        let f = self.features(obs, train);
        let prior = self.prior.forward_t(obs, train);
        let posterior = truth.map(|t| self.posterior.forward_t(&Tensor::cat(&[obs, t], 1), train));
        let z = posterior.as_ref().unwrap_or(&prior).sample(1, h, w);
        VaeOutput {
            prediction: self.head(&f, &z, mask),
            prior,
            posterior,
        }
    }

    /// Inference (eval mode, no gradients): one backbone pass, `n` prior samples, their mean
    /// and unbiased standard deviation. `n` ≥ 2 for a meaningful deviation. The prior noise
    /// is drawn from libtorch's generator; [`VaeUnet::imagine_with`] takes it given.
    pub fn imagine(&self, obs: &Tensor, mask: &Tensor, n: i64) -> Imagined {
        let (b, h, w) = (obs.size()[0], obs.size()[2], obs.size()[3]);
        let c = self.latent_channels();
        let eps = Tensor::randn([n, b, c, h, w], (Kind::Float, obs.device()));
        self.imagine_with(obs, mask, &eps)
    }

    /// Latent channels of the prior (the `ε` of [`VaeUnet::imagine_with`] is `(n, B, this,
    /// H, W)`).
    pub fn latent_channels(&self) -> i64 {
        self.prior.mu.ws.size()[0]
    }

    /// [`VaeUnet::imagine`] with the prior noise `eps`, `(n, B, latent, H, W)`: a pure
    /// function of its inputs.
    pub fn imagine_with(&self, obs: &Tensor, mask: &Tensor, eps: &Tensor) -> Imagined {
        let n = eps.size()[0];
        tch::no_grad(|| {
            let (b, h, w) = (obs.size()[0], obs.size()[2], obs.size()[3]);
            let f = self.features(obs, false);
            let prior = self.prior.forward_t(obs, false);
            let z = prior.sample_with(eps);
            let c = f.size()[1];
            let f = f
                .unsqueeze(0)
                .expand([n, b, c, h, w], false)
                .reshape([n * b, c, h, w]);
            // The mask is per frame (B or 1 of them): apply it after splitting the samples.
            let ones = Tensor::ones([1, 1, 1, 1], (Kind::Float, obs.device()));
            let out = self.head(&f, &z, &ones).view([n, b, 1, h, w]) * mask.unsqueeze(0);
            Imagined {
                mean: out.mean_dim(0i64, false, Kind::Float),
                std: if n > 1 {
                    out.std_dim(0i64, true, false)
                } else {
                    out.get(0).zeros_like()
                },
            }
        })
    }
}

/// Number of trainable parameters in `vs`.
pub fn trainable_parameters(vs: &nn::VarStore) -> i64 {
    vs.trainable_variables()
        .iter()
        .map(Tensor::numel)
        .map(|n| n as i64)
        .sum()
}
