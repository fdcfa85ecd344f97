//! The learned planner's network (tch): a dueling Q-network over the two egocentric
//! windows, its weights file, and the cache that spares asking it twice for one state.
//!
//! Sized for a two-core CPU: three strided convolutions take the 32×32 windows to 4×4, one
//! 256-unit layer follows, and the value and advantage heads share it (339,625 parameters;
//! the reference network reached about 181 M by flattening the whole map into a 1024-unit
//! layer).
//!
//! `Q(s, a) = V(s) + A(s, a) − mean_a A(s, a)`, the dueling architecture of Wang et al.
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

use super::{ActionValues, Observation, CHANNELS, HEADINGS, WINDOW};

/// Why a network cannot be had.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NetworkError {
    /// The weights file is missing or does not fit the network.
    #[error("ddqn weights {path}: {why}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// Why.
        why: String,
    },
}

/// The dueling Q-network.
#[derive(Debug)]
pub struct QNetwork {
    conv1: nn::Conv2D,
    conv2: nn::Conv2D,
    conv3: nn::Conv2D,
    hidden: nn::Linear,
    value: nn::Linear,
    advantage: nn::Linear,
}

impl QNetwork {
    fn new(p: &nn::Path) -> QNetwork {
        let strided = |pad| nn::ConvConfig {
            stride: 2,
            padding: pad,
            ..Default::default()
        };
        let flat = 64 * (WINDOW as i64 / 8) * (WINDOW as i64 / 8);
        QNetwork {
            conv1: nn::conv2d(p / "conv1", CHANNELS as i64, 32, 4, strided(1)),
            conv2: nn::conv2d(p / "conv2", 32, 64, 4, strided(1)),
            conv3: nn::conv2d(p / "conv3", 64, 64, 3, strided(1)),
            hidden: nn::linear(p / "hidden", flat, 256, Default::default()),
            value: nn::linear(p / "value", 256, 1, Default::default()),
            advantage: nn::linear(p / "advantage", 256, HEADINGS as i64, Default::default()),
        }
    }
}

impl Module for QNetwork {
    /// `(B, CHANNELS, WINDOW, WINDOW)` → `(B, HEADINGS)`.
    fn forward(&self, x: &Tensor) -> Tensor {
        let h = x
            .apply(&self.conv1)
            .relu()
            .apply(&self.conv2)
            .relu()
            .apply(&self.conv3)
            .relu()
            .flatten(1, -1)
            .apply(&self.hidden)
            .relu();
        let a = h.apply(&self.advantage);
        h.apply(&self.value) + &a - a.mean_dim(-1, true, Kind::Float)
    }
}

/// A network with its variables.
#[derive(Debug)]
pub struct QNet {
    /// The variables.
    pub vs: nn::VarStore,
    /// The network.
    pub net: QNetwork,
}

impl QNet {
    /// A freshly initialised network on `device`.
    pub fn new(device: Device) -> QNet {
        let vs = nn::VarStore::new(device);
        let net = QNetwork::new(&vs.root());
        QNet { vs, net }
    }

    /// The network saved at `path` (safetensors).
    ///
    /// # Errors
    /// The file is missing or does not fit.
    pub fn load(path: &Path) -> Result<QNet, NetworkError> {
        let weights = |why: String| NetworkError::Weights {
            path: path.to_owned(),
            why,
        };
        if !path.is_file() {
            return Err(weights(
                "no such file (train one with `hetpatrol train-planner`)".to_owned(),
            ));
        }
        let mut n = QNet::new(Device::Cpu);
        n.vs.load(path)
            .map_err(|e| weights(format!("does not fit the ddqn network ({e})")))?;
        Ok(n)
    }

    /// Saves every variable (safetensors when the extension is `.safetensors`).
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn save(&self, path: &Path) -> Result<(), NetworkError> {
        self.vs.save(path).map_err(|e| NetworkError::Weights {
            path: path.to_owned(),
            why: e.to_string(),
        })
    }

    /// Trainable parameters.
    pub fn parameters(&self) -> i64 {
        self.vs
            .trainable_variables()
            .iter()
            .map(Tensor::numel)
            .sum::<usize>() as i64
    }

    /// The values of one observation, `None` if the network fails or gives a non-finite
    /// value.
    pub fn values(&self, o: &Observation) -> Option<[f32; HEADINGS]> {
        let q = tch::no_grad(|| self.net.forward(&batch(&[o], self.vs.device())));
        let v: Vec<f32> = Vec::<f32>::try_from(q.view([-1])).ok()?;
        let v: [f32; HEADINGS] = v.try_into().ok()?;
        v.iter().all(|x| x.is_finite()).then_some(v)
    }
}

/// Observations as one `(B, CHANNELS, WINDOW, WINDOW)` tensor.
pub fn batch(obs: &[&Observation], device: Device) -> Tensor {
    let flat: Vec<f32> = obs.iter().flat_map(|o| o.0.iter().copied()).collect();
    windows(Tensor::from_slice(&flat), obs.len(), device)
}

/// Observations stored as bytes (`v·255`, as a replay memory keeps them) as one
/// `(B, CHANNELS, WINDOW, WINDOW)` tensor of values in [0, 1].
pub fn batch_u8(obs: &[&[u8]], device: Device) -> Tensor {
    let flat: Vec<u8> = obs.iter().flat_map(|o| o.iter().copied()).collect();
    windows(
        Tensor::from_slice(&flat).to_kind(Kind::Float) / 255.0,
        obs.len(),
        device,
    )
}

/// `n` observations' values, one after the other, as the network's input shape.
fn windows(flat: Tensor, n: usize, device: Device) -> Tensor {
    flat.view([n as i64, CHANNELS as i64, WINDOW as i64, WINDOW as i64])
        .to_device(device)
}

/// How many recent outputs are kept: every planner of a fleet's consensus asks for the same
/// few observations of a state (one per vehicle, alone and after the claims before it).
const CACHE: usize = 64;

struct Cached {
    net: QNet,
    recent: Vec<(u64, [f32; HEADINGS])>,
    next: usize,
}

/// A network as the planner asks it, with the cache of its recent outputs.
pub struct NetworkValues(Mutex<Cached>);

impl std::fmt::Debug for NetworkValues {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NetworkValues").finish_non_exhaustive()
    }
}

impl NetworkValues {
    /// The planner's values from `net`.
    pub fn new(net: QNet) -> NetworkValues {
        NetworkValues(Mutex::new(Cached {
            net,
            recent: Vec::with_capacity(CACHE),
            next: 0,
        }))
    }

    /// The network saved at `path`.
    ///
    /// # Errors
    /// As [`QNet::load`].
    pub fn load(path: &Path) -> Result<NetworkValues, NetworkError> {
        QNet::load(path).map(NetworkValues::new)
    }

    /// Runs `f` on the network (a trainer's update), and forgets the cached outputs.
    pub fn with_net<T>(&self, f: impl FnOnce(&mut QNet) -> T) -> T {
        let mut c = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        c.recent.clear();
        c.next = 0;
        f(&mut c.net)
    }
}

impl ActionValues for NetworkValues {
    fn values(&self, o: &Observation) -> Option<[f32; HEADINGS]> {
        let key = o.fingerprint();
        let mut c = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((_, v)) = c.recent.iter().find(|(k, _)| *k == key) {
            return Some(*v);
        }
        let v = c.net.values(o)?;
        if c.recent.len() < CACHE {
            c.recent.push((key, v));
        } else {
            let at = c.next;
            c.recent[at] = (key, v);
        }
        c.next = (c.next + 1) % CACHE;
        Some(v)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_network_has_the_size_it_says() {
        // conv1 10·32·4·4 + 32, conv2 32·64·4·4 + 64, conv3 64·64·3·3 + 64,
        // hidden 1024·256 + 256, value 256 + 1, advantage 256·8 + 8.
        let by_hand = (10 * 32 * 16 + 32)
            + (32 * 64 * 16 + 64)
            + (64 * 64 * 9 + 64)
            + (1024 * 256 + 256)
            + (256 + 1)
            + (256 * 8 + 8);
        assert_eq!(by_hand, 339_625);
        assert_eq!(QNet::new(Device::Cpu).parameters(), by_hand);
    }

    #[test]
    fn advantages_are_centred_and_values_cached() {
        tch::manual_seed(3);
        let n = QNet::new(Device::Cpu);
        let o = Observation(vec![0.5; Observation::LEN]);
        let x = batch(&[&o], Device::Cpu);
        let a = tch::no_grad(|| {
            let h = x
                .apply(&n.net.conv1)
                .relu()
                .apply(&n.net.conv2)
                .relu()
                .apply(&n.net.conv3)
                .relu()
                .flatten(1, -1)
                .apply(&n.net.hidden)
                .relu();
            (h.apply(&n.net.value), h.apply(&n.net.advantage))
        });
        let q = n.values(&o).unwrap();
        // The mean of Q over actions is V: the advantages sum to zero.
        let mean = q.iter().sum::<f32>() / 8.0;
        assert!((mean - a.0.double_value(&[0, 0]) as f32).abs() < 1e-5);
        let values = NetworkValues::new(n);
        assert_eq!(values.values(&o), Some(q));
        assert_eq!(values.values(&o), Some(q), "from the cache");
    }

    #[test]
    fn a_missing_or_foreign_weights_file_is_a_clear_error() {
        let err = QNet::load(Path::new("/nonexistent/ddqn.safetensors")).unwrap_err();
        assert!(err.to_string().contains("train-planner"), "{err}");
        let dir = std::env::temp_dir().join(format!("ddqn-foreign-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("other.safetensors");
        let vs = nn::VarStore::new(Device::Cpu);
        let _ = nn::linear(vs.root() / "x", 3, 2, Default::default());
        vs.save(&f).unwrap();
        let err = QNet::load(&f).unwrap_err();
        assert!(err.to_string().contains("does not fit"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
