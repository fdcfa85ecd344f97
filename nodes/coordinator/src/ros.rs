//! The `coordinator` node: [`Idleness`] over DDS: idleness maps, rewards and fleet metrics.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `/world/event` | `hetpatrol_msgs/WorldEvent` | map |
//! | in | `/importance_estimate/image` | `sensor_msgs/Image` `32FC1` (ω̂, stamped) | map |
//! | in | `/world/ground_truth` | `std_msgs/Float32MultiArray` | map (for estimate errors) |
//! | out | `/idleness/asv`, `/idleness/total` | `std_msgs/Float32MultiArray` | map |
//! | out | `/asv_k/reward`, `/drone_k/reward` | `hetpatrol_msgs/AgentReward` | event |
//! | out | `/fleet/metrics` | `hetpatrol_msgs/FleetMetrics` | command (the world's barrier) |
//!
//! For every world state the node waits for the estimate of that same state (matched by
//! stamp), then applies the event exactly as the headless bus does: ages and resets idleness
//! around the agents that acted, pays eq. 4 / eq. 9 rewards against the estimate (plus λ),
//! and publishes the maps, the rewards and the metrics. The metrics of a state are the
//! world's go-ahead for the next event. Coverage comes from the visited cells the states
//! report; the weighted idleness weighs by the estimate; estimate errors are filled in while
//! a ground truth is known (simulation), NaN otherwise.
use std::collections::BTreeMap;
use std::time::Duration;

use futures::stream::{select_all, LocalBoxStream, StreamExt};
use hetpatrol_grid::{Cell, GridMap, Square, VisitedMask};
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::hetpatrol_msgs::{
    AgentReward, FleetMetrics as FleetMetricsMsg, WorldEvent, FLEET_METRICS_TOPIC, REWARD_TOPIC,
    WORLD_EVENT_TOPIC,
};
use hetpatrol_msgs::sensor_msgs::{Image, IMPORTANCE_ESTIMATE_IMAGE_TOPIC};
use hetpatrol_msgs::std_msgs::{
    Float32MultiArray, Header, ASV_IDLENESS_TOPIC, GROUND_TRUTH_TOPIC, TOTAL_IDLENESS_TOPIC,
};
use hetpatrol_msgs::topics::{asv_id, drone_id, vehicle_topic};
use hetpatrol_shell::convert::{self, Reject};
use hetpatrol_shell::ros2_client::{MessageInfo, Publisher, ReadError};
use hetpatrol_shell::{publish, qos, Error, NodeSetup};

use crate::{Acted, CoordinatorParams, FleetMetrics, Idleness, Rewards};

/// The coordinator's state apart from DDS: applies world states with their estimates.
#[derive(Debug)]
pub struct Coordinator {
    map: std::sync::Arc<GridMap>,
    idleness: Idleness,
    visited: VisitedMask,
    rewards: Rewards,
    lambda: f64,
    asvs: Vec<Cell>,
    drones: Vec<Cell>,
    acted: Vec<bool>,
    /// Metrics after each state applied, in order.
    pub history: Vec<FleetMetricsMsg>,
}

/// The fleet's cells of a state.
///
/// # Errors
/// [`Reject`] for an inconsistent state or a vehicle off the map.
pub fn state_cells(map: &GridMap, ev: &WorldEvent) -> Result<(Vec<Cell>, Vec<Cell>), Reject> {
    ev.check().map_err(|e| Reject::Refused(e.to_string()))?;
    let cells = |rows: &[i32], cols: &[i32]| -> Result<Vec<Cell>, Reject> {
        rows.iter()
            .zip(cols)
            .map(|(&r, &c)| {
                let cell = Cell::new(r, c);
                if map.contains(cell) {
                    Ok(cell)
                } else {
                    Err(Reject::OffMap(cell))
                }
            })
            .collect()
    };
    Ok((
        cells(&ev.asv_rows, &ev.asv_cols)?,
        cells(&ev.drone_rows, &ev.drone_cols)?,
    ))
}

impl Coordinator {
    /// A coordinator over `map`; `drone_square` marks whole camera squares visited.
    ///
    /// # Errors
    /// [`Error::Setup`] for parameters out of range.
    pub fn new(
        map: std::sync::Arc<GridMap>,
        params: &CoordinatorParams,
        drone_square: Option<Square>,
    ) -> Result<Coordinator, Error> {
        let idleness = params
            .idleness(&map)
            .map_err(|e| Error::Setup(e.to_string()))?;
        Ok(Coordinator {
            visited: VisitedMask::new(&map, drone_square),
            idleness,
            rewards: Rewards::default(),
            lambda: params.min_information_importance,
            asvs: Vec::new(),
            drones: Vec::new(),
            acted: Vec::new(),
            history: Vec::new(),
            map,
        })
    }

    /// The idleness maps.
    pub fn idleness(&self) -> &Idleness {
        &self.idleness
    }

    /// The rewards of the last event.
    pub fn rewards(&self) -> &Rewards {
        &self.rewards
    }

    /// The visited mask built from the states.
    pub fn visited(&self) -> &VisitedMask {
        &self.visited
    }

    /// Applies state `ev` with the estimate of that state; `truth`, when known, scores the
    /// estimate. Returns the metrics.
    ///
    /// # Errors
    /// [`Reject`] for a state that does not fit the map or the estimate.
    pub fn apply(
        &mut self,
        ev: &WorldEvent,
        estimate: &[f32],
        truth: Option<&[f32]>,
    ) -> Result<FleetMetricsMsg, Reject> {
        let (asvs, drones) = state_cells(&self.map, ev)?;
        if estimate.len() != self.map.rows() * self.map.cols() {
            return Err(Reject::WrongShape {
                what: "estimate",
                expected: (self.map.rows() * self.map.cols()).to_string(),
                found: estimate.len().to_string(),
            });
        }
        let map = &*self.map;
        self.asvs = asvs;
        self.drones = drones;
        self.acted.clone_from(&ev.drone_captured);
        if ev.event_count > 0 {
            for (&r, &c) in ev.sample_rows.iter().zip(&ev.sample_cols) {
                self.visited.mark_sample(map, Cell::new(r, c));
            }
            for (k, &d) in self.drones.iter().enumerate() {
                if self.acted[k] {
                    self.visited.mark_snapshot(map, d);
                }
            }
            self.idleness.update(
                map,
                Acted {
                    asv_moved: ev.asv_moved,
                    asvs: &self.asvs,
                    drones: &self.drones,
                    drone_acted: &self.acted,
                },
                estimate,
                self.lambda,
                &mut self.rewards,
            );
        } else {
            self.rewards.asv = vec![None; self.asvs.len()];
            self.rewards.drone = vec![None; self.drones.len()];
        }
        let m = FleetMetrics::measure(map, &self.idleness, &self.visited, estimate);
        let scores = truth
            .filter(|t| t.len() == estimate.len())
            .map(|t| estimate_errors(estimate, t, map.water_mask()));
        let (mse, rmse, w_rmse) = scores.unwrap_or((f32::NAN, f32::NAN, f32::NAN));
        let msg = FleetMetricsMsg {
            header: Header::map(ev.header.stamp),
            event_index: ev.event_count.saturating_sub(1),
            sim_time: ev.sim_time,
            coverage: m.coverage as f32,
            mean_asv_idleness: m.mean_asv_idleness as f32,
            mean_total_idleness: m.mean_total_idleness as f32,
            weighted_idleness: m.weighted_idleness as f32,
            estimate_mse: mse,
            estimate_rmse: rmse,
            estimate_w_rmse: w_rmse,
        };
        self.history.push(msg.clone());
        Ok(msg)
    }
}

/// MSE, RMSE and importance-weighted RMSE of `p` against `y` over water (SYSTEM.md §8).
fn estimate_errors(p: &[f32], y: &[f32], water: &[bool]) -> (f32, f32, f32) {
    let (mut se, mut wse, mut wy, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for i in 0..p.len() {
        if water[i] {
            let d = f64::from(p[i]) - f64::from(y[i]);
            se += d * d;
            wse += d * d * f64::from(y[i]);
            wy += f64::from(y[i]);
            n += 1;
        }
    }
    if n == 0 {
        return (f32::NAN, f32::NAN, f32::NAN);
    }
    let mse = se / n as f64;
    let w = if wy > 0.0 {
        (wse / wy).sqrt()
    } else {
        f64::NAN
    };
    (mse as f32, mse.sqrt() as f32, w as f32)
}

#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct EstimatorSection {
    influence_side: usize,
    influence_drone_visited_map: bool,
}

impl hetpatrol_params::Validate for EstimatorSection {
    fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
        Ok(())
    }
}

enum Input {
    Event(Result<(WorldEvent, MessageInfo), ReadError>),
    Estimate(Result<(Image, MessageInfo), ReadError>),
    Truth(Result<(Float32MultiArray, MessageInfo), ReadError>),
    Tick,
}

/// Runs the coordinator until the world's last state or shutdown; returns its final state.
///
/// # Errors
/// Setup failures or DDS errors.
pub fn run(setup: &NodeSetup) -> Result<Coordinator, Error> {
    let params: CoordinatorParams = setup.node_params("coordinator")?;
    let world: hetpatrol_shell::WorldSection = setup.params.node("world_sim", "")?;
    let est: EstimatorSection = setup.params.node("estimator", "")?;
    let cell = world.cell_size_or_default();
    let map = convert::load_map(&world.map_file, cell)?;
    let square = Square::new(params.influence_side).map_err(|e| Error::Setup(e.to_string()))?;
    let _ = est.influence_side;
    let mut coord = Coordinator::new(
        map.clone(),
        &params,
        est.influence_drone_visited_map.then_some(square),
    )?;
    let (n_asv, n_drone) = (world.asv_starts.len(), world.drone_starts.len());

    let mut node = setup.node()?;
    let rejects = node.rejects().clone();
    let name = node.name().to_owned();
    let asv_idle_pub = node.publisher::<Float32MultiArray>(ASV_IDLENESS_TOPIC, qos::map())?;
    let total_idle_pub = node.publisher::<Float32MultiArray>(TOTAL_IDLENESS_TOPIC, qos::map())?;
    let metrics_pub = node.publisher::<FleetMetricsMsg>(FLEET_METRICS_TOPIC, qos::command())?;
    let topic = |id: &str| {
        vehicle_topic(id, REWARD_TOPIC).map_err(|e| Error::Setup(format!("topic name: {e}")))
    };
    let mut asv_reward: Vec<(String, Publisher<AgentReward>)> = Vec::new();
    for k in 0..n_asv {
        let id = asv_id(k);
        let p = node.publisher(&topic(&id)?, qos::event())?;
        asv_reward.push((id, p));
    }
    let mut drone_reward: Vec<(String, Publisher<AgentReward>)> = Vec::new();
    for k in 0..n_drone {
        let id = drone_id(k);
        let p = node.publisher(&topic(&id)?, qos::event())?;
        drone_reward.push((id, p));
    }
    let events = node.subscription::<WorldEvent>(WORLD_EVENT_TOPIC, qos::map())?;
    let estimates = node.subscription::<Image>(IMPORTANCE_ESTIMATE_IMAGE_TOPIC, qos::map())?;
    let truths = node.subscription::<Float32MultiArray>(GROUND_TRUTH_TOPIC, qos::map())?;
    let streams: Vec<LocalBoxStream<'_, Input>> = vec![
        events.async_stream().map(Input::Event).boxed_local(),
        estimates.async_stream().map(Input::Estimate).boxed_local(),
        truths.async_stream().map(Input::Truth).boxed_local(),
        smol::Timer::interval(Duration::from_millis(50))
            .map(|_| Input::Tick)
            .boxed_local(),
    ];
    let mut inputs = select_all(streams);
    let mut states: BTreeMap<Time, WorldEvent> = BTreeMap::new();
    let mut images: BTreeMap<Time, Vec<f32>> = BTreeMap::new();
    let mut truth: Option<Vec<f32>> = None;
    let mut last: Option<Time> = None;
    let result: Result<(), Error> = smol::block_on(async {
        while let Some(input) = inputs.next().await {
            match input {
                Input::Tick => {
                    if setup.shutdown.requested() {
                        return Ok(());
                    }
                }
                Input::Event(Ok((ev, _))) => {
                    if last.is_none_or(|l| ev.header.stamp > l) {
                        states.insert(ev.header.stamp, ev);
                    }
                }
                Input::Estimate(Ok((img, _))) => match convert::field_from_image(&map, &img) {
                    Ok(f) => {
                        if last.is_none_or(|l| img.header.stamp > l) {
                            images.insert(img.header.stamp, f);
                        }
                    }
                    Err(r) => rejects.reject(&name, IMPORTANCE_ESTIMATE_IMAGE_TOPIC, r.kind(), &r),
                },
                Input::Truth(Ok((t, _))) => match convert::field_from_array(&map, &t) {
                    Ok(f) => truth = Some(f),
                    Err(r) => rejects.reject(&name, GROUND_TRUTH_TOPIC, r.kind(), &r),
                },
                Input::Event(Err(e)) | Input::Estimate(Err(e)) | Input::Truth(Err(e)) => {
                    rejects.reject(&name, "(input)", "undecodable", &e);
                }
            }
            // Apply every state whose estimate is in, oldest first.
            while let Some((&stamp, _)) = states.iter().next() {
                let Some(estimate) = images.get(&stamp) else {
                    break;
                };
                let ev = states.remove(&stamp).unwrap_or_default();
                let m = match coord.apply(&ev, estimate, truth.as_deref()) {
                    Ok(m) => m,
                    Err(r) => {
                        rejects.reject(&name, WORLD_EVENT_TOPIC, r.kind(), &r);
                        continue;
                    }
                };
                last = Some(stamp);
                images = images.split_off(&stamp);
                images.remove(&stamp);
                publish(
                    &asv_idle_pub,
                    ASV_IDLENESS_TOPIC,
                    convert::grid_array(&map, coord.idleness().asv())?,
                )?;
                publish(
                    &total_idle_pub,
                    TOTAL_IDLENESS_TOPIC,
                    convert::grid_array(&map, coord.idleness().total())?,
                )?;
                let reward = |id: &str, r: f64| AgentReward {
                    header: Header::map(stamp),
                    agent_id: id.to_owned(),
                    reward: r,
                    event_index: m.event_index,
                };
                for (k, (id, p)) in asv_reward.iter().enumerate() {
                    if let Some(Some(r)) = coord.rewards().asv.get(k) {
                        publish(p, REWARD_TOPIC, reward(id, *r))?;
                    }
                }
                for (k, (id, p)) in drone_reward.iter().enumerate() {
                    if let Some(Some(r)) = coord.rewards().drone.get(k) {
                        publish(p, REWARD_TOPIC, reward(id, *r))?;
                    }
                }
                publish(&metrics_pub, FLEET_METRICS_TOPIC, m)?;
                if ev.done {
                    smol::Timer::after(Duration::from_millis(300)).await;
                    return Ok(());
                }
            }
        }
        Ok(())
    });
    drop(inputs);
    result?;
    Ok(coord)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn applies_events_like_the_headless_bus() {
        let map = Arc::new(GridMap::from_text(&"1 1 1 1 1 1\n".repeat(6)).unwrap());
        let params = CoordinatorParams {
            influence_side: 3,
            influence_radius: 1.0,
            ..CoordinatorParams::default()
        };
        let mut c = Coordinator::new(map.clone(), &params, None).unwrap();
        let mut reference = params.idleness(&map).unwrap();
        let mut rewards = Rewards::default();
        let estimate = vec![0.5f32; 36];
        let init = WorldEvent {
            asv_rows: vec![1],
            asv_cols: vec![1],
            asv_samples: vec![0],
            drone_rows: vec![4],
            drone_cols: vec![4],
            drone_captured: vec![false],
            drone_waiting: vec![true],
            ..WorldEvent::default()
        };
        let m0 = c.apply(&init, &estimate, None).unwrap();
        assert_eq!(m0.coverage, 0.0);
        assert!(m0.estimate_mse.is_nan());
        let ev = WorldEvent {
            header: Header::map(Time { sec: 2, nanosec: 0 }),
            event_count: 1,
            asv_moved: true,
            asv_rows: vec![3],
            asv_cols: vec![1],
            asv_samples: vec![2],
            sample_rows: vec![2, 3],
            sample_cols: vec![1, 1],
            ..init.clone()
        };
        let truth = vec![0.5f32; 36];
        let m1 = c.apply(&ev, &estimate, Some(&truth)).unwrap();
        reference.update(
            &map,
            Acted {
                asv_moved: true,
                asvs: &[Cell::new(3, 1)],
                drones: &[Cell::new(4, 4)],
                drone_acted: &[false],
            },
            &estimate,
            1.0,
            &mut rewards,
        );
        assert_eq!(c.idleness().asv(), reference.asv());
        assert_eq!(c.idleness().total(), reference.total());
        assert_eq!(c.rewards(), &rewards);
        assert_eq!(m1.estimate_mse, 0.0);
        assert!((m1.coverage - 2.0 / 36.0).abs() < 1e-6);
        let off = WorldEvent {
            asv_rows: vec![30],
            ..ev
        };
        assert_eq!(
            c.apply(&off, &estimate, None).unwrap_err().kind(),
            "off_map"
        );
        assert_eq!(
            c.apply(&init, &[0.0; 3], None).unwrap_err().kind(),
            "wrong_size"
        );
    }
}
