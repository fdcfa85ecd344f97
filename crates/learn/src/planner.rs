//! `hetpatrol train-planner`: trains the learned ASV planner (`asv:planner: ddqn`) on the
//! headless fleet.
//!
//! Dueling double DQN (van Hasselt et al., Wang et al.) with prioritised replay (Schaul et
//! al.: α 0.2, β annealed from 0.4 to 1), one network shared by every ASV. The fleet is the
//! real one — every node core on the headless bus — so the network learns from what its node
//! will be fed: the ASV nodes run the `ddqn` planner against an exploring stand-in for the
//! network ([`Explorer`]), and each transition is one vehicle's move:
//!
//! * observation and allowed headings: what its node's planner saw ([`AsvNode::decision`]);
//! * reward: what the coordinator paid it for that move (thesis eq. 4), scaled by the disk's
//!   cell count so a reward is about one cell's worth;
//! * next observation: its next decision's.
//!
//! Exploration is ε-greedy with the draw seeded by the observation's fingerprint and the
//! episode: every ASV node computes the whole fleet's consensus, and all of them must agree
//! on what each vehicle does.
//!
//! Episodes take turns over the lake kinds of `--lakes`: the fixed map, and generated lakes
//! (a new one per episode, as `hetpatrol train` draws them). The windows the network sees are
//! centred on the vehicle, so a network trained on many lakes is one that transfers to a lake
//! it has never seen.
//!
//! Validation runs the network's greedy policy on held-out seeds 20000.. of every lake kind
//! and scores the ASV weighted idleness `Σ w_A·GT / |water|` at the episode's last frame
//! (lower is better), next to the random movers' and the greedy planner's on the same seeds.
//! The best network by that score is `best.safetensors`, the last `last.safetensors`, each
//! with its target network and optimiser moments beside it, and `state.json` for `--resume`;
//! `validation.csv` and `validation.png` hold the curve. The replay memory is not saved: a
//! resumed run refills it before it learns again. `--init` starts a new run from trained
//! weights, which are then the first candidate for the best.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{ensure, Context, Result};
use hetpatrol_asv::ddqn::network::{batch_u8, NetworkValues, QNet};
use hetpatrol_asv::ddqn::{Observation, HEADINGS};
use hetpatrol_asv::{ActionValues, AsvPlanner, Decision};
use hetpatrol_estimator::vae::tch::{self, nn::Module, Device, Kind, Tensor};
use hetpatrol_fleet::{FleetParams, HeadlessBus, ScenarioArgs};
use hetpatrol_grid::{Disk, LoadedMap};
use hetpatrol_protocol::Stamp;
use hetpatrol_world::lakes::LakeShape;
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tracing::info;

use crate::adam::Adam;
use crate::train::{lake_of_episode, parse_lakes, parse_range, LakeKind, VALIDATION_SEED0};

/// First seed of training episodes: apart from the test (10000..) and validation (20000..)
/// seeds, and from the estimator's training seeds.
pub const PLANNER_SEED0: u64 = 3_000_000;

/// `hetpatrol train-planner`.
#[derive(clap::Args, Debug, Clone)]
pub struct TrainPlannerArgs {
    #[command(flatten)]
    /// The fleet and lake trained on.
    pub fleet: ScenarioArgs,
    /// The estimate the planners read while training: miopic (fast) or any estimator the
    /// params accept (vae, a weights file).
    #[arg(long, default_value = "miopic")]
    pub estimator: String,
    /// Training episodes in all (a resumed run counts those done).
    #[arg(long, default_value_t = 600)]
    pub episodes: usize,
    /// Stop after this many minutes of this run, wherever it is (checkpoints are kept).
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Events per episode.
    #[arg(long, default_value_t = 320)]
    pub frames: usize,
    /// Validation episodes (seeds 20000..).
    #[arg(long, default_value_t = 6)]
    pub val_episodes: usize,
    /// Validate and checkpoint every this many episodes.
    #[arg(long, default_value_t = 20)]
    pub val_every: usize,
    /// Minibatch size.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Adam's learning rate.
    #[arg(long, default_value_t = 2e-4)]
    pub lr: f64,
    /// Discount per move.
    #[arg(long, default_value_t = 0.95)]
    pub gamma: f64,
    /// Transitions the replay memory holds (two u8 observations each, 20 KiB).
    #[arg(long, default_value_t = 40_000)]
    pub memory: usize,
    /// Transitions gathered before learning starts.
    #[arg(long, default_value_t = 2_000)]
    pub warmup: usize,
    /// One gradient step every this many transitions.
    #[arg(long, default_value_t = 2)]
    pub train_every: usize,
    /// Gradient steps between copies of the online network into the target network.
    #[arg(long, default_value_t = 1_000)]
    pub target_every: usize,
    /// ε at the start and at the end of its decay.
    #[arg(long, value_name = "START-END", default_value = "1.0-0.05", value_parser = parse_pair)]
    pub epsilon: (f64, f64),
    /// Fraction of the episodes over which ε decays.
    #[arg(long, default_value_t = 0.5)]
    pub epsilon_fraction: f64,
    /// Prioritised replay's α.
    #[arg(long, default_value_t = 0.2)]
    pub alpha: f64,
    /// Threads libtorch uses.
    #[arg(long, default_value_t = 1)]
    pub torch_threads: i32,
    /// Continue the run in `--out` from its `last` checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Seed of network initialisation and sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder: checkpoints, `state.json`, `validation.csv`, `card.json`.
    #[arg(long)]
    pub out: PathBuf,
    /// Lakes the episodes take turns on: `embedded` (the fixed map: --map, the params'
    /// map_file or the embedded lake) and `random` (a new generated lake each episode, the
    /// fleet started together at a random place on it). Validation covers the same kinds.
    #[arg(long, default_value = "embedded")]
    pub lakes: String,
    /// Rows of generated random lakes, `MIN-MAX`.
    #[arg(long, value_name = "MIN-MAX", default_value = "32-112", value_parser = parse_range)]
    pub lake_rows: (usize, usize),
    /// Columns of generated random lakes, `MIN-MAX`.
    #[arg(long, value_name = "MIN-MAX", default_value = "24-80", value_parser = parse_range)]
    pub lake_cols: (usize, usize),
    /// Start from these weights (online and target network) instead of a fresh network; the
    /// optimiser and the replay memory start empty.
    #[arg(long, value_name = "WEIGHTS", conflicts_with = "resume")]
    pub init: Option<PathBuf>,
}

fn parse_pair(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s.split_once('-').ok_or("expected START-END")?;
    let a: f64 = a.trim().parse().map_err(|e| format!("{e}"))?;
    let b: f64 = b.trim().parse().map_err(|e| format!("{e}"))?;
    if !(0.0..=1.0).contains(&a) || !(0.0..=1.0).contains(&b) {
        return Err("ε must be in [0, 1]".to_owned());
    }
    Ok((a, b))
}

/// The network with ε-greedy exploration, seeded by what it sees.
pub struct Explorer {
    net: Arc<NetworkValues>,
    epsilon_bits: AtomicU32,
    salt: AtomicU64,
}

impl Explorer {
    /// Explores around `net`, greedy until [`Explorer::set`].
    pub fn new(net: Arc<NetworkValues>) -> Explorer {
        Explorer {
            net,
            epsilon_bits: AtomicU32::new(0f32.to_bits()),
            salt: AtomicU64::new(0),
        }
    }

    /// ε, and the episode's salt for the draws.
    pub fn set(&self, epsilon: f64, salt: u64) {
        self.epsilon_bits
            .store((epsilon as f32).to_bits(), Ordering::Relaxed);
        self.salt.store(salt, Ordering::Relaxed);
    }
}

impl ActionValues for Explorer {
    fn values(&self, o: &Observation) -> Option<[f32; HEADINGS]> {
        let eps = f32::from_bits(self.epsilon_bits.load(Ordering::Relaxed));
        if eps > 0.0 {
            let mut rng =
                ChaCha8Rng::seed_from_u64(o.fingerprint() ^ self.salt.load(Ordering::Relaxed));
            if rng.gen::<f32>() < eps {
                let mut v = [0.0f32; HEADINGS];
                for x in &mut v {
                    *x = rng.gen();
                }
                return Some(v);
            }
        }
        self.net.values(o)
    }
}

/// A binary sum tree over priorities: sampling proportional to priority in O(log n).
struct SumTree {
    cap: usize,
    tree: Vec<f64>,
}

impl SumTree {
    fn new(cap: usize) -> SumTree {
        SumTree {
            cap,
            tree: vec![0.0; 2 * cap],
        }
    }

    fn total(&self) -> f64 {
        self.tree[1]
    }

    fn get(&self, i: usize) -> f64 {
        self.tree[self.cap + i]
    }

    fn set(&mut self, i: usize, p: f64) {
        let mut at = self.cap + i;
        self.tree[at] = p;
        while at > 1 {
            at /= 2;
            self.tree[at] = self.tree[2 * at] + self.tree[2 * at + 1];
        }
    }

    /// The leaf whose cumulative range holds `mass` (0 ≤ mass < total).
    fn find(&self, mut mass: f64) -> usize {
        let mut at = 1;
        while at < self.cap {
            let left = self.tree[2 * at];
            if mass < left || self.tree[2 * at + 1] <= 0.0 {
                at *= 2;
            } else {
                mass -= left;
                at = 2 * at + 1;
            }
        }
        at - self.cap
    }
}

/// One observation as bytes: every layer lies in [0, 1], and a byte keeps it to 1/255 at a
/// quarter of the memory.
fn quantise(o: &Observation) -> Vec<u8> {
    o.0.iter()
        .map(|&v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect()
}

struct Transition {
    obs: Vec<u8>,
    action: u8,
    reward: f32,
    next: Vec<u8>,
    next_allowed: [bool; HEADINGS],
}

/// Prioritised replay memory.
struct Memory {
    items: Vec<Transition>,
    priorities: SumTree,
    next: usize,
    max_priority: f64,
    alpha: f64,
}

impl Memory {
    fn new(cap: usize, alpha: f64) -> Memory {
        Memory {
            items: Vec::with_capacity(cap),
            priorities: SumTree::new(cap.next_power_of_two()),
            next: 0,
            max_priority: 1.0,
            alpha,
        }
    }

    fn len(&self) -> usize {
        self.items.len()
    }

    fn push(&mut self, t: Transition) {
        let cap = self.items.capacity();
        let at = if self.items.len() < cap {
            self.items.push(t);
            self.items.len() - 1
        } else {
            self.items[self.next] = t;
            self.next
        };
        self.next = (at + 1) % cap;
        self.priorities.set(at, self.max_priority.powf(self.alpha));
    }

    /// `n` indices drawn by priority, stratified, and their importance weights at `beta`.
    fn sample(&self, n: usize, beta: f64, rng: &mut ChaCha8Rng) -> (Vec<usize>, Vec<f32>) {
        let total = self.priorities.total();
        let len = self.items.len();
        let mut idx = Vec::with_capacity(n);
        for k in 0..n {
            let mass = (k as f64 + rng.gen::<f64>()) * total / n as f64;
            idx.push(
                self.priorities
                    .find(mass.min(total * (1.0 - 1e-12)))
                    .min(len - 1),
            );
        }
        let min_p = idx
            .iter()
            .map(|&i| self.priorities.get(i) / total)
            .fold(f64::INFINITY, f64::min);
        let max_w = (len as f64 * min_p).powf(-beta);
        let w = idx
            .iter()
            .map(|&i| {
                let p = self.priorities.get(i) / total;
                ((len as f64 * p).powf(-beta) / max_w) as f32
            })
            .collect();
        (idx, w)
    }

    fn update(&mut self, idx: &[usize], errors: &[f32]) {
        for (&i, &e) in idx.iter().zip(errors) {
            let p = f64::from(e.abs()) + 1e-3;
            self.max_priority = self.max_priority.max(p);
            self.priorities.set(i, p.powf(self.alpha));
        }
    }
}

/// Where a run stands, for `--resume`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
struct State {
    episodes: usize,
    gradient_steps: usize,
    transitions: usize,
    best_validation: Option<f64>,
    best_episode: Option<usize>,
    random_validation: Option<f64>,
    /// The greedy planner's score on the same seeds: the planner to beat.
    greedy_validation: Option<f64>,
    seconds: f64,
}

/// What made the weights.
#[derive(Clone, Debug, Serialize)]
struct Card<'a> {
    network: &'static str,
    parameters: i64,
    algorithm: &'static str,
    lake: String,
    init: Option<String>,
    fleet: String,
    lambda: f64,
    estimator: &'a str,
    frames: usize,
    episodes: usize,
    gradient_steps: usize,
    transitions: usize,
    batch: usize,
    lr: f64,
    gamma: f64,
    memory: usize,
    epsilon: (f64, f64),
    epsilon_decay_episodes: f64,
    alpha: f64,
    beta: String,
    target_every: usize,
    train_seeds: String,
    validation_seeds: String,
    validation: &'static str,
    best_validation: Option<f64>,
    best_episode: Option<usize>,
    random_validation: Option<f64>,
    greedy_validation: Option<f64>,
    seconds: f64,
    machine: String,
    command: String,
}

/// One vehicle's open transition: what it saw and chose, and what it has been paid since.
struct Open {
    obs: Vec<u8>,
    action: u8,
    reward: f64,
}

/// The ASV weighted idleness at the end of one episode of `bus`.
fn final_weighted_idleness(bus: &mut HeadlessBus, seed: u64, frames: usize) -> Result<f64> {
    bus.reset(seed);
    for _ in 0..frames {
        bus.step()?;
    }
    let idleness = bus.idleness();
    Ok(idleness.weighted(idleness.asv(), bus.world().truth().values()))
}

/// Where the episodes happen: the fixed map, generated lakes, or both in turn.
struct Lakes {
    kinds: Vec<LakeKind>,
    fixed: LoadedMap,
    shape: LakeShape,
}

impl Lakes {
    /// The kind of lake of training episode `episode` (counted over the whole run, so a
    /// resumed run keeps the rotation).
    fn kind(&self, episode: usize) -> &LakeKind {
        &self.kinds[episode % self.kinds.len()]
    }

    /// A fleet for episode `seed` of `kind` whose ASVs ask `values`.
    fn bus(
        &self,
        kind: &LakeKind,
        params: &FleetParams,
        seed: u64,
        values: Option<Arc<dyn ActionValues>>,
    ) -> Result<HeadlessBus> {
        let (loaded, p) = match kind {
            LakeKind::Fixed(_) => (self.fixed.clone(), params.clone()),
            LakeKind::Random => {
                let (map, p) = lake_of_episode(kind, params, seed, &self.shape);
                let loaded = LoadedMap::from_map(map, p.world.cell_size_m, "random lake")?;
                (loaded, p)
            }
        };
        let (bus, _) = HeadlessBus::with_values(loaded, &p, seed, estimator_of(&p)?, values)?;
        Ok(bus)
    }

    /// `episodes` validation episodes (seeds 20000..) of every kind: one fleet for the fixed
    /// map, reset per seed, and one per random lake.
    fn validation(
        &self,
        params: &FleetParams,
        episodes: usize,
        values: Option<Arc<dyn ActionValues>>,
    ) -> Result<Validation> {
        let mut v = Validation::default();
        for kind in &self.kinds {
            let first = v.buses.len();
            for k in 0..episodes {
                let seed = VALIDATION_SEED0 + k as u64;
                if k == 0 || matches!(kind, LakeKind::Random) {
                    v.buses.push(self.bus(kind, params, seed, values.clone())?);
                }
                let bus = if matches!(kind, LakeKind::Fixed(_)) {
                    first
                } else {
                    v.buses.len() - 1
                };
                v.episodes.push((kind_name(kind), bus, seed));
            }
        }
        Ok(v)
    }
}

/// The per-kind validation scores as trailing CSV columns.
fn columns(by_kind: &[(&'static str, f64)]) -> String {
    by_kind.iter().map(|(_, v)| format!(",{v:.6}")).collect()
}

fn kind_name(kind: &LakeKind) -> &'static str {
    match kind {
        LakeKind::Fixed(_) => "embedded",
        LakeKind::Random => "random",
    }
}

/// The held-out episodes a network is scored on.
#[derive(Default)]
struct Validation {
    buses: Vec<HeadlessBus>,
    /// (lake kind, fleet, seed) per episode.
    episodes: Vec<(&'static str, usize, u64)>,
}

impl Validation {
    /// The mean ASV weighted idleness over every episode, and per lake kind.
    fn score(&mut self, frames: usize) -> Result<(f64, Vec<(&'static str, f64)>)> {
        let mut by_kind: Vec<(&'static str, f64, usize)> = Vec::new();
        for &(kind, bus, seed) in &self.episodes {
            let v = final_weighted_idleness(&mut self.buses[bus], seed, frames)?;
            match by_kind.iter_mut().find(|(k, _, _)| *k == kind) {
                Some(e) => (e.1, e.2) = (e.1 + v, e.2 + 1),
                None => by_kind.push((kind, v, 1)),
            }
        }
        let n: usize = by_kind.iter().map(|e| e.2).sum();
        let total: f64 = by_kind.iter().map(|e| e.1).sum();
        Ok((
            total / n.max(1) as f64,
            by_kind
                .into_iter()
                .map(|(k, s, n)| (k, s / n.max(1) as f64))
                .collect(),
        ))
    }
}

fn estimator_of(params: &FleetParams) -> Result<Box<dyn hetpatrol_estimator::Estimator>> {
    let (e, _) = hetpatrol_estimator::select::build(&params.estimator, params.model_fleet())?;
    Ok(e)
}

struct Learner {
    online: Arc<NetworkValues>,
    target: QNet,
    adam: Adam,
    rng: ChaCha8Rng,
}

impl Learner {
    /// One gradient step on a prioritised minibatch; returns the mean loss.
    fn step(&mut self, mem: &mut Memory, a: &TrainPlannerArgs, beta: f64) -> f64 {
        let (idx, w) = mem.sample(a.batch, beta, &mut self.rng);
        let pick = |f: &dyn Fn(&Transition) -> &[u8]| -> Vec<&[u8]> {
            idx.iter().map(|&i| f(&mem.items[i])).collect()
        };
        let obs = batch_u8(&pick(&|t| &t.obs), Device::Cpu);
        let next = batch_u8(&pick(&|t| &t.next), Device::Cpu);
        let actions: Vec<i64> = idx
            .iter()
            .map(|&i| i64::from(mem.items[i].action))
            .collect();
        let rewards: Vec<f32> = idx.iter().map(|&i| mem.items[i].reward).collect();
        let mask: Vec<f32> = idx
            .iter()
            .flat_map(|&i| {
                mem.items[i]
                    .next_allowed
                    .map(|b| if b { 0.0 } else { -1e9 })
            })
            .collect();
        let actions = Tensor::from_slice(&actions).view([-1, 1]);
        let rewards = Tensor::from_slice(&rewards);
        let mask = Tensor::from_slice(&mask).view([-1, HEADINGS as i64]);
        let weights = Tensor::from_slice(&w);
        let gamma = a.gamma;
        let target = &self.target;
        let (loss, errors) = self.online.with_net(|net| {
            let y = tch::no_grad(|| {
                // Double DQN: the online network picks the next action among the allowed
                // ones, the target network values it.
                let best = (net.net.forward(&next) + &mask).argmax(-1, true);
                let q_next = target
                    .net
                    .forward(&next)
                    .gather(-1, &best, false)
                    .view([-1]);
                &rewards + q_next * gamma
            });
            let q = net.net.forward(&obs).gather(-1, &actions, false).view([-1]);
            let td = &q - &y;
            let loss =
                (q.smooth_l1_loss(&y, tch::Reduction::None, 1.0) * &weights).mean(Kind::Float);
            self.adam.backward_step(&loss);
            let errors: Vec<f32> = Vec::<f32>::try_from(td.detach()).unwrap_or_default();
            (loss.double_value(&[]), errors)
        });
        mem.update(&idx, &errors);
        loss
    }

    fn sync_target(&mut self) -> Result<()> {
        let online = &self.online;
        let target = &mut self.target;
        online.with_net(|n| target.vs.copy(&n.vs))?;
        Ok(())
    }
}

fn save_checkpoint(dir: &Path, name: &str, l: &Learner) -> Result<()> {
    let path = dir.join(format!("{name}.safetensors"));
    l.online.with_net(|n| n.save(&path))?;
    l.target
        .save(&dir.join(format!("{name}.target.safetensors")))?;
    l.adam.save(&Adam::path_beside(&path))?;
    Ok(())
}

/// `validation.png` from `validation.csv`: the learned fleet's score against the random
/// one's, with the greedy planner's as a level line.
fn plot_validation(dir: &Path, greedy: Option<f64>) -> Result<()> {
    let text = std::fs::read_to_string(dir.join("validation.csv")).context("validation.csv")?;
    let (mut learned, mut random) = (Vec::new(), Vec::new());
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
        if let [episode, _, _, _, v, r, ..] = f[..] {
            learned.push((episode, v));
            random.push((episode, r));
        }
    }
    hetpatrol_render::plot_lines(
        &dir.join("validation.png"),
        "ddqn: ASV weighted idleness on the validation seeds (lower is better)",
        "training episode",
        "ASV weighted idleness at the last frame",
        &[
            ("ddqn, greedy policy".to_owned(), learned),
            ("random fleet".to_owned(), random.clone()),
            (
                "greedy planner".to_owned(),
                greedy.map_or_else(Vec::new, |g| random.iter().map(|&(e, _)| (e, g)).collect()),
            ),
        ],
        false,
    )
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(v)?)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Episodes trained, in all.
    pub episodes: usize,
    /// The best validation score (ASV weighted idleness, lower is better) and its episode.
    pub best: Option<(f64, usize)>,
    /// The random fleet's score on the same validation seeds.
    pub random: f64,
}

/// Runs `hetpatrol train-planner`.
///
/// # Errors
/// Bad arguments, a fleet that cannot be built or stalls, files that cannot be written, a
/// `--resume` without a run to resume.
pub fn run(a: TrainPlannerArgs) -> Result<Outcome> {
    ensure!(
        a.episodes > 0 && a.frames >= 2,
        "--episodes and --frames must be positive"
    );
    ensure!(
        a.batch > 0 && a.memory >= a.batch,
        "--memory must hold at least a batch"
    );
    ensure!(a.warmup >= a.batch, "--warmup must be at least --batch");
    tch::set_num_threads(a.torch_threads.max(1));
    tch::manual_seed(a.seed as i64);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut params = a.fleet.params()?;
    params.asv.planner = AsvPlanner::Ddqn;
    params.estimator.estimator = hetpatrol_estimator::select::EstimatorChoice::parse(&a.estimator)
        .with_context(|| format!("--estimator {}", a.estimator))?;
    let loaded: LoadedMap = a.fleet.map(&params)?;
    let lakes = Lakes {
        kinds: parse_lakes(&a.lakes, Arc::clone(&loaded.map))?,
        fixed: loaded.clone(),
        shape: LakeShape {
            rows: a.lake_rows,
            cols: a.lake_cols,
            ..LakeShape::default()
        },
    };
    let disk = Disk::new(params.coordinator.influence_radius)?;
    let reward_scale = 1.0 / disk.len().max(1) as f64;

    let mut state = State::default();
    let online = Arc::new(NetworkValues::new(QNet::new(Device::Cpu)));
    let mut learner = Learner {
        target: QNet::new(Device::Cpu),
        adam: online.with_net(|n| Adam::new(&n.vs, a.lr)),
        online,
        rng: ChaCha8Rng::seed_from_u64(a.seed ^ 0x9e37_79b9),
    };
    if a.resume {
        let last = a.out.join("last.safetensors");
        let s: State = serde_json::from_str(
            &std::fs::read_to_string(a.out.join("state.json"))
                .with_context(|| format!("--resume: no run in {}", a.out.display()))?,
        )
        .context("state.json")?;
        learner.online.with_net(|n| n.vs.load(&last))?;
        learner
            .target
            .vs
            .load(a.out.join("last.target.safetensors"))?;
        learner.adam.load(&Adam::path_beside(&last))?;
        info!(
            "resuming at episode {} ({} gradient steps)",
            s.episodes, s.gradient_steps
        );
        state = s;
    } else {
        if let Some(init) = &a.init {
            let start = QNet::load(init)?;
            learner.online.with_net(|n| n.vs.copy(&start.vs))?;
            info!("starting from {}", init.display());
        }
        learner.sync_target()?;
    }

    let explorer = Arc::new(Explorer::new(Arc::clone(&learner.online)));
    let exploring = || Some(Arc::clone(&explorer) as Arc<dyn ActionValues>);
    // The fixed map's fleet lives through the run; a random lake gets a fleet per episode.
    let mut fixed_bus = lakes
        .kinds
        .iter()
        .find(|k| matches!(k, LakeKind::Fixed(_)))
        .map(|k| lakes.bus(k, &params, PLANNER_SEED0, exploring()))
        .transpose()?;
    let mut validation = lakes.validation(
        &params,
        a.val_episodes,
        Some(Arc::clone(&learner.online) as Arc<dyn ActionValues>),
    )?;
    for (planner, score) in [
        (AsvPlanner::Random, &mut state.random_validation),
        (AsvPlanner::Greedy, &mut state.greedy_validation),
    ] {
        if score.is_none() {
            let mut p = params.clone();
            p.asv.planner = planner;
            let (v, by_kind) = lakes
                .validation(&p, a.val_episodes, None)?
                .score(a.frames)?;
            info!("{planner:?} fleet on the validation seeds: ASV weighted idleness {v:.4} {by_kind:?}");
            *score = Some(v);
        }
    }

    let mut memory = Memory::new(a.memory, a.alpha);
    let mut csv = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(a.out.join("validation.csv"))
        .context("validation.csv")?;
    if state.episodes == 0 {
        let per_kind: String = lakes
            .kinds
            .iter()
            .map(|k| format!(",validation_{}", kind_name(k)))
            .collect();
        writeln!(
            csv,
            "episode,gradient_steps,epsilon,loss,validation,random{per_kind}"
        )?;
    }
    if a.init.is_some() && state.episodes == 0 {
        // The starting weights are the first candidate: a run that never beats them keeps them.
        let (v, by_kind) = validation.score(a.frames)?;
        writeln!(
            csv,
            "0,0,{:.4},NaN,{v:.6},{:.6}{}",
            a.epsilon.0,
            state.random_validation.unwrap_or(f64::NAN),
            columns(&by_kind)
        )?;
        info!("the starting weights on the validation seeds: {v:.4} {by_kind:?}");
        state.best_validation = Some(v);
        state.best_episode = Some(0);
        save_checkpoint(&a.out, "best", &learner)?;
    }
    let bar = ProgressBar::new(a.episodes as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes {msg} [{elapsed} < {eta}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(state.episodes as u64);
    let started = Instant::now();
    let seconds_before = state.seconds;
    let decay = (a.epsilon_fraction * a.episodes as f64).max(1.0);
    let asvs = params.world.asv_starts.len();
    let mut loss_sum = 0.0;
    let mut loss_n = 0usize;
    let mut since_train = 0usize;
    while state.episodes < a.episodes {
        if a.minutes
            .is_some_and(|m| started.elapsed().as_secs_f64() > m * 60.0)
        {
            info!("--minutes reached at episode {}", state.episodes);
            break;
        }
        let progress = (state.episodes as f64 / decay).min(1.0);
        let epsilon = a.epsilon.0 + (a.epsilon.1 - a.epsilon.0) * progress;
        let beta = 0.4 + 0.6 * (state.episodes as f64 / a.episodes as f64);
        let seed = PLANNER_SEED0 + state.episodes as u64;
        explorer.set(epsilon, seed);
        let mut own_bus;
        let bus = match (lakes.kind(state.episodes), fixed_bus.as_mut()) {
            (LakeKind::Fixed(_), Some(b)) => {
                b.reset(seed);
                b
            }
            (kind, _) => {
                own_bus = lakes.bus(kind, &params, seed, exploring())?;
                &mut own_bus
            }
        };
        let mut open: Vec<Option<Open>> = (0..asvs).map(|_| None).collect();
        let mut seen: Vec<Option<Stamp>> = vec![None; asvs];
        for _ in 0..a.frames {
            bus.step()?;
            for (k, r) in bus.rewards().asv.iter().enumerate() {
                if let (Some(r), Some(Some(o))) = (r, open.get_mut(k)) {
                    o.reward += r * reward_scale;
                }
            }
            for k in 0..asvs {
                let Some((stamp, d)) = bus.planners()[k].decision() else {
                    continue;
                };
                if seen[k] == Some(*stamp) {
                    continue;
                }
                seen[k] = Some(*stamp);
                let Decision {
                    observation,
                    allowed,
                    action,
                    ..
                } = d;
                let obs = quantise(observation);
                if let Some(prev) = open[k].take() {
                    memory.push(Transition {
                        obs: prev.obs,
                        action: prev.action,
                        reward: prev.reward as f32,
                        next: obs.clone(),
                        next_allowed: *allowed,
                    });
                    state.transitions += 1;
                    since_train += 1;
                }
                open[k] = Some(Open {
                    obs,
                    action: *action,
                    reward: 0.0,
                });
            }
            if memory.len() >= a.warmup {
                while since_train >= a.train_every {
                    since_train -= a.train_every;
                    loss_sum += learner.step(&mut memory, &a, beta);
                    loss_n += 1;
                    state.gradient_steps += 1;
                    if state.gradient_steps % a.target_every == 0 {
                        learner.sync_target()?;
                    }
                }
            } else {
                since_train = 0;
            }
        }
        state.episodes += 1;
        bar.inc(1);
        if state.episodes % a.val_every == 0 || state.episodes == a.episodes {
            let (v, by_kind) = validation.score(a.frames)?;
            let loss = if loss_n > 0 {
                loss_sum / loss_n as f64
            } else {
                f64::NAN
            };
            (loss_sum, loss_n) = (0.0, 0);
            writeln!(
                csv,
                "{},{},{epsilon:.4},{loss:.6},{v:.6},{:.6}{}",
                state.episodes,
                state.gradient_steps,
                state.random_validation.unwrap_or(f64::NAN),
                columns(&by_kind)
            )?;
            csv.flush()?;
            bar.set_message(format!(
                "ε {epsilon:.2} validation {v:.4} (random {:.4})",
                state.random_validation.unwrap_or(f64::NAN)
            ));
            if state.best_validation.is_none_or(|b| v < b) {
                state.best_validation = Some(v);
                state.best_episode = Some(state.episodes);
                save_checkpoint(&a.out, "best", &learner)?;
            }
            state.seconds = seconds_before + started.elapsed().as_secs_f64();
            save_checkpoint(&a.out, "last", &learner)?;
            write_json(&a.out.join("state.json"), &state)?;
            plot_validation(&a.out, state.greedy_validation)?;
        }
    }
    bar.finish();
    state.seconds = seconds_before + started.elapsed().as_secs_f64();
    write_json(&a.out.join("state.json"), &state)?;
    let card = Card {
        network:
            "dueling Q-network over two 32x32 egocentric windows of 5 layers (nodes/asv/src/ddqn)",
        parameters: learner.online.with_net(|n| n.parameters()),
        algorithm: "double DQN, prioritised replay, hard target updates, epsilon-greedy",
        lake: if lakes.kinds.iter().any(|k| matches!(k, LakeKind::Random)) {
            format!(
                "{} in turn: {} (random lakes {}-{} rows x {}-{} columns, a new one per episode)",
                a.lakes,
                loaded.description,
                a.lake_rows.0,
                a.lake_rows.1,
                a.lake_cols.0,
                a.lake_cols.1
            )
        } else {
            loaded.description.clone()
        },
        init: a.init.as_ref().map(|p| p.display().to_string()),
        fleet: format!(
            "{} ASVs + {} drones",
            asvs,
            params.world.roster().map_or(0, |r| r.drones)
        ),
        lambda: params.coordinator.min_information_importance,
        estimator: &a.estimator,
        frames: a.frames,
        episodes: state.episodes,
        gradient_steps: state.gradient_steps,
        transitions: state.transitions,
        batch: a.batch,
        lr: a.lr,
        gamma: a.gamma,
        memory: a.memory,
        epsilon: a.epsilon,
        epsilon_decay_episodes: decay,
        alpha: a.alpha,
        beta: format!("0.4 annealed linearly to 1 over {} episodes", a.episodes),
        target_every: a.target_every,
        train_seeds: format!("{PLANNER_SEED0}..{}", PLANNER_SEED0 + state.episodes as u64),
        validation_seeds: format!(
            "{VALIDATION_SEED0}..{}",
            VALIDATION_SEED0 + a.val_episodes as u64
        ),
        validation: "mean ASV weighted idleness sum(w_A*GT)/|water| at the last frame, greedy policy, over the validation seeds of every lake kind",
        best_validation: state.best_validation,
        best_episode: state.best_episode,
        random_validation: state.random_validation,
        greedy_validation: state.greedy_validation,
        seconds: state.seconds,
        machine: format!(
            "{} CPU threads, libtorch threads {}",
            std::thread::available_parallelism().map_or(0, usize::from),
            a.torch_threads
        ),
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    write_json(&a.out.join("card.json"), &card)?;
    plot_validation(&a.out, state.greedy_validation)?;
    info!(
        "done: {} episodes, best validation {:?} (random {:?})",
        state.episodes, state.best_validation, state.random_validation
    );
    Ok(Outcome {
        episodes: state.episodes,
        best: state.best_validation.zip(state.best_episode),
        random: state.random_validation.unwrap_or(f64::NAN),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_sum_tree_draws_in_proportion() {
        // Priorities 1, 2, 3, 4 (total 10): masses 0..1 → 0, 1..3 → 1, 3..6 → 2, 6..10 → 3.
        let mut t = SumTree::new(4);
        for (i, p) in [1.0, 2.0, 3.0, 4.0].into_iter().enumerate() {
            t.set(i, p);
        }
        assert_eq!(t.total(), 10.0);
        let found: Vec<usize> = [0.5, 1.5, 2.9, 3.1, 5.9, 6.1, 9.9]
            .into_iter()
            .map(|m| t.find(m))
            .collect();
        assert_eq!(found, vec![0, 1, 1, 2, 2, 3, 3]);
        t.set(3, 0.0);
        assert_eq!(t.total(), 6.0);
        assert_eq!(t.find(5.99), 2);
    }

    #[test]
    fn importance_weights_are_one_for_equal_priorities() {
        let mut m = Memory::new(8, 0.2);
        for k in 0..8u8 {
            m.push(Transition {
                obs: vec![k],
                action: k % 8,
                reward: 0.0,
                next: vec![k],
                next_allowed: [true; HEADINGS],
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (idx, w) = m.sample(8, 0.4, &mut rng);
        // Stratified over equal priorities: one draw from each eighth of the mass.
        assert_eq!(idx, (0..8).collect::<Vec<_>>());
        assert!(w.iter().all(|&x| (x - 1.0).abs() < 1e-6));
        // An error of 9 gives item 0 priority (9 + 0.001)^0.2 against 1: (9.001)^0.2 = 1.552.
        m.update(&[0], &[9.0]);
        assert!((m.priorities.get(0) - 9.001f64.powf(0.2)).abs() < 1e-9);
    }

    #[test]
    fn exploration_agrees_for_one_observation_and_episode() {
        let net = Arc::new(NetworkValues::new(QNet::new(Device::Cpu)));
        let e = Explorer::new(Arc::clone(&net));
        let o = Observation(vec![0.25; Observation::LEN]);
        e.set(1.0, 7);
        let a = e.values(&o).unwrap();
        assert_eq!(e.values(&o).unwrap(), a, "every node draws the same");
        e.set(1.0, 8);
        assert_ne!(e.values(&o).unwrap(), a, "another episode draws anew");
        e.set(0.0, 8);
        assert_eq!(e.values(&o), net.values(&o), "greedy is the network");
    }

    /// A small run on a pond: 2 ASVs, no drone, 60 events an episode. The learned fleet must
    /// leave less importance-weighted idleness than the random movers on the same
    /// validation seeds.
    #[test]
    fn a_small_run_improves_on_random() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            a: TrainPlannerArgs,
        }
        let dir = tempfile::tempdir().unwrap();
        let mut grid = String::new();
        for r in 0..20 {
            let row: Vec<&str> = (0..20)
                .map(|c| {
                    let island = (8..12).contains(&r) && (8..12).contains(&c);
                    let shore = r == 0 || c == 0 || r == 19 || c == 19;
                    if island || shore {
                        "0"
                    } else {
                        "1"
                    }
                })
                .collect();
            grid.push_str(&row.join(" "));
            grid.push('\n');
        }
        let map = dir.path().join("pond.txt");
        std::fs::write(&map, grid).unwrap();
        let out = dir.path().join("run");
        let args = [
            "t",
            "--map",
            map.to_str().unwrap(),
            "--no-drones",
            "-p",
            "world_sim:asv_starts:=[4,4,15,15]",
            "--episodes",
            "30",
            "--frames",
            "60",
            "--val-episodes",
            "4",
            "--val-every",
            "10",
            "--warmup",
            "64",
            "--batch",
            "32",
            "--train-every",
            "2",
            "--target-every",
            "200",
            "--memory",
            "5000",
            "--lr",
            "5e-4",
            "--out",
            out.to_str().unwrap(),
        ];
        let o = run(Cli::parse_from(args).a).unwrap();
        let (best, at) = o.best.unwrap();
        eprintln!(
            "learned {best:.4} (episode {at}) against random {:.4}",
            o.random
        );
        assert!(
            best < o.random,
            "learned {best:.4} against random {:.4}",
            o.random
        );
        for f in [
            "best.safetensors",
            "last.safetensors",
            "state.json",
            "card.json",
            "validation.csv",
        ] {
            assert!(out.join(f).is_file(), "{f}");
        }
        // The shipped loader reads what the trainer wrote.
        NetworkValues::load(&out.join("best.safetensors")).unwrap();
    }

    /// `--lakes embedded,random`: episodes alternate, the fixed map keeps one fleet for all
    /// its validation seeds, and every random validation episode has a lake of its own.
    #[test]
    fn validation_covers_every_lake_kind() {
        let fixed = hetpatrol_grid::MapSource::embedded().load().unwrap();
        let mut params = FleetParams::defaults().unwrap();
        params.asv.planner = AsvPlanner::Random;
        let lakes = Lakes {
            kinds: parse_lakes("embedded,random", Arc::clone(&fixed.map)).unwrap(),
            fixed: fixed.clone(),
            shape: LakeShape::default(),
        };
        assert!(matches!(lakes.kind(0), LakeKind::Fixed(_)));
        assert!(matches!(lakes.kind(1), LakeKind::Random));
        assert!(matches!(lakes.kind(2), LakeKind::Fixed(_)));
        let v = lakes.validation(&params, 3, None).unwrap();
        let kinds: Vec<&str> = v.episodes.iter().map(|e| e.0).collect();
        assert_eq!(
            kinds,
            ["embedded"; 3]
                .into_iter()
                .chain(["random"; 3])
                .collect::<Vec<_>>()
        );
        assert_eq!(
            v.buses.len(),
            4,
            "one fleet for the fixed map, one per random lake"
        );
        assert!(v.episodes[..3].iter().all(|e| e.1 == 0));
        let maps: Vec<&hetpatrol_grid::GridMap> =
            v.buses.iter().map(|b| b.world().map().as_ref()).collect();
        assert_eq!(maps[0], fixed.map.as_ref());
        for (i, m) in maps.iter().enumerate().skip(1) {
            assert_ne!(*m, fixed.map.as_ref(), "random lake {i} is the fixed map");
            assert!(
                maps[i + 1..].iter().all(|o| o != m),
                "random lake {i} repeats"
            );
        }
    }

    #[test]
    fn bytes_keep_a_layer_to_within_half_a_step() {
        let o = Observation(vec![0.0, 0.5, 1.0, 1.7, -0.2, 0.123]);
        assert_eq!(quantise(&o), vec![0, 128, 255, 255, 0, 31]);
    }
}
