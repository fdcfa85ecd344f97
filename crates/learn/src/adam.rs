//! Adam whose moments survive a restart: `hetpatrol train --resume` continues the same
//! optimiser, not a fresh one.
//!
//! tch's `nn::Adam` keeps its moments inside libtorch where they cannot be read or saved, so a
//! resumed run used to begin with zero moments and a bias correction from step 1 — a jolt as
//! large as the first steps of training. This is the same update as PyTorch's Adam (no
//! weight decay, no AMSGrad), on the var store's trainable variables by name, with the
//! moments and the step count written to a safetensors file beside each checkpoint.
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use hetpatrol_estimator::vae::tch::{self, nn, Kind, Tensor};

/// Adam over the trainable variables of a var store.
#[derive(Debug)]
pub struct Adam {
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    step: i64,
    /// `(name, variable, first moment, second moment)`, sorted by name.
    slots: Vec<(String, Tensor, Tensor, Tensor)>,
}

impl Adam {
    /// Adam at rate `lr`, betas 0.9/0.999, ε 1e-8 (PyTorch's defaults), with zero moments.
    pub fn new(vs: &nn::VarStore, lr: f64) -> Adam {
        let mut vars: Vec<(String, Tensor)> = vs
            .variables()
            .into_iter()
            .filter(|(_, t)| t.requires_grad())
            .collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let slots = vars
            .into_iter()
            .map(|(name, t)| {
                let (m, v) = (t.zeros_like(), t.zeros_like());
                (name, t, m, v)
            })
            .collect();
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            step: 0,
            slots,
        }
    }

    /// Sets the learning rate for the next steps.
    pub fn set_lr(&mut self, lr: f64) {
        self.lr = lr;
    }

    /// Steps taken (the bias corrections' t).
    pub fn steps(&self) -> i64 {
        self.step
    }

    /// Back-propagates `loss` and takes one step.
    pub fn backward_step(&mut self, loss: &Tensor) {
        for (_, p, _, _) in &mut self.slots {
            p.zero_grad();
        }
        loss.backward();
        self.step += 1;
        let t = self.step as i32;
        let bc1 = 1.0 - self.beta1.powi(t);
        let bc2 = 1.0 - self.beta2.powi(t);
        let step_size = self.lr / bc1;
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        tch::no_grad(|| {
            for (_, p, m, v) in &mut self.slots {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let _ = m.lerp_(&g, 1.0 - b1);
                let _ = v.g_mul_scalar_(b2);
                let _ = v.addcmul_(&(&g * (1.0 - b2)), &g);
                let denom = (v.sqrt() / bc2.sqrt()) + eps;
                let _ = p.g_add_(&(&*m / denom * (-step_size)));
            }
        });
    }

    /// The moments file of checkpoint `ckpt`: `X.safetensors` → `X.adam.safetensors`.
    pub fn path_beside(ckpt: &Path) -> PathBuf {
        let stem = ckpt
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        ckpt.with_file_name(format!("{stem}.adam.safetensors"))
    }

    /// Writes the moments and the step count to `path`.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut named: Vec<(String, Tensor)> = Vec::with_capacity(2 * self.slots.len() + 1);
        named.push(("step".into(), Tensor::from_slice(&[self.step])));
        for (name, _, m, v) in &self.slots {
            named.push((format!("m.{name}"), m.shallow_clone()));
            named.push((format!("v.{name}"), v.shallow_clone()));
        }
        Tensor::write_safetensors(&named, path)
            .with_context(|| format!("writing the Adam moments to {}", path.display()))
    }

    /// Reads moments saved by [`Adam::save`] for this same network. A file for another
    /// network (a missing variable or a different shape) is an error naming it.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let what = || format!("reading the Adam moments in {}", path.display());
        let named = Tensor::read_safetensors(path).with_context(what)?;
        let find = |key: &str| named.iter().find(|(n, _)| n == key).map(|(_, t)| t);
        let step = find("step")
            .and_then(|t| t.to_kind(Kind::Int64).f_int64_value(&[0]).ok())
            .filter(|&s| s >= 0)
            .with_context(|| format!("{}: no step count", what()))?;
        for (name, p, m, v) in &mut self.slots {
            for (prefix, slot) in [("m", &mut *m), ("v", &mut *v)] {
                let key = format!("{prefix}.{name}");
                let Some(saved) = find(&key) else {
                    bail!("{}: no {key}: the moments of another network", what());
                };
                if saved.size() != p.size() {
                    bail!(
                        "{}: {key} is {:?}, the variable {:?}",
                        what(),
                        saved.size(),
                        p.size()
                    );
                }
                tch::no_grad(|| slot.copy_(&saved.to_kind(slot.kind()).to_device(slot.device())));
            }
        }
        self.step = step;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hetpatrol_estimator::vae::tch::{nn::Module, nn::OptimizerConfig, Device};

    /// A small network and a fixed regression problem; `like` gives the network the same
    /// weights as another (no draw from libtorch's global generator, which other tests use).
    fn problem(like: Option<&nn::VarStore>) -> (nn::VarStore, nn::Sequential, Tensor, Tensor) {
        let mut vs = nn::VarStore::new(Device::Cpu);
        let net = nn::seq()
            .add(nn::linear(vs.root() / "a", 3, 8, Default::default()))
            .add_fn(|x| x.tanh())
            .add(nn::linear(vs.root() / "b", 8, 1, Default::default()));
        if let Some(other) = like {
            vs.copy(other).expect("same variables");
        }
        let x = Tensor::linspace(-2.0, 2.0, 48, (Kind::Float, Device::Cpu)).view([16, 3]);
        let y = x.sum_dim_intlist(1, true, Kind::Float).sin();
        (vs, net, x, y)
    }

    fn loss(net: &nn::Sequential, x: &Tensor, y: &Tensor) -> Tensor {
        (net.forward(x) - y).square().mean(Kind::Float)
    }

    fn flat(vs: &nn::VarStore) -> Vec<f32> {
        let mut vars: Vec<_> = vs.variables().into_iter().collect();
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        vars.iter()
            .flat_map(|(_, t)| Vec::<f32>::try_from(&t.flatten(0, -1)).unwrap_or_default())
            .collect()
    }

    #[test]
    fn steps_like_libtorch_adam() {
        let (vs_a, net_a, x, y) = problem(None);
        let (vs_b, net_b, _, _) = problem(Some(&vs_a));
        let mut ours = Adam::new(&vs_a, 1e-2);
        let mut theirs = nn::Adam::default().build(&vs_b, 1e-2).expect("adam");
        for _ in 0..20 {
            ours.backward_step(&loss(&net_a, &x, &y));
            theirs.backward_step(&loss(&net_b, &x, &y));
        }
        let (a, b) = (flat(&vs_a), flat(&vs_b));
        assert_eq!(a.len(), b.len());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f32::max);
        assert!(worst < 1e-5, "largest difference {worst}");
        assert_eq!(ours.steps(), 20);
    }

    #[test]
    fn a_restart_from_saved_moments_continues_the_same_run() {
        let dir = std::env::temp_dir().join(format!("hetpatrol-adam-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let file = Adam::path_beside(&dir.join("last.safetensors"));
        assert_eq!(file.file_name().expect("name"), "last.adam.safetensors");
        // One run of 10 steps, and one of 5 steps, saved, reloaded and 5 more.
        let (vs_0, _, _, _) = problem(None);
        let (vs_a, net_a, x, y) = problem(Some(&vs_0));
        let mut straight = Adam::new(&vs_a, 1e-2);
        for _ in 0..10 {
            straight.backward_step(&loss(&net_a, &x, &y));
        }
        let (vs_b, net_b, _, _) = problem(Some(&vs_0));
        let mut first = Adam::new(&vs_b, 1e-2);
        for _ in 0..5 {
            first.backward_step(&loss(&net_b, &x, &y));
        }
        first.save(&file).expect("save");
        let mut second = Adam::new(&vs_b, 1e-2);
        second.load(&file).expect("load");
        assert_eq!(second.steps(), 5);
        for _ in 0..5 {
            second.backward_step(&loss(&net_b, &x, &y));
        }
        assert_eq!(flat(&vs_a), flat(&vs_b), "bit-exact across the restart");
        // Fresh moments would have taken another path.
        let (vs_c, net_c, _, _) = problem(Some(&vs_0));
        let mut fresh = Adam::new(&vs_c, 1e-2);
        for k in 0..10 {
            if k == 5 {
                fresh = Adam::new(&vs_c, 1e-2);
            }
            fresh.backward_step(&loss(&net_c, &x, &y));
        }
        assert_ne!(flat(&vs_a), flat(&vs_c));
        // Moments of another network are refused, naming the file.
        let other = nn::VarStore::new(Device::Cpu);
        let _ = nn::linear(other.root() / "a", 3, 4, Default::default());
        let e = Adam::new(&other, 1e-2)
            .load(&file)
            .expect_err("another network");
        assert!(format!("{e:#}").contains("last.adam.safetensors"), "{e:#}");
        std::fs::write(&file, b"garbage").expect("write");
        let e = Adam::new(&vs_b, 1e-2).load(&file).expect_err("corrupt");
        assert!(format!("{e:#}").contains("last.adam.safetensors"), "{e:#}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
