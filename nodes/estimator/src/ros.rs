//! The `estimator` node: [`Observations`] over DDS, publishing the importance estimate.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `/asv_k/water_sample` | `hetpatrol_msgs/WaterSample` | sensor (best effort without sim time) |
//! | in | `/drone_k/snapshot` | `hetpatrol_msgs/DroneSnapshot` | sensor (best effort without sim time) |
//! | in | `/world/event` | `hetpatrol_msgs/WorldEvent` | map (with sim time only) |
//! | out | `/importance_estimate` | `std_msgs/Float32MultiArray`, dims `rows`, `cols` | map |
//! | out | `/importance_estimate/grid` | `nav_msgs/OccupancyGrid`, 0–100, −1 land, frame `map` | map |
//! | out | `/importance_estimate/image` | `sensor_msgs/Image` `32FC1`, stamped | map |
//! | out | `/importance_estimate/stddev` | `std_msgs/Float32MultiArray`, dims `rows`, `cols` (estimators with a std only) | map |
//!
//! The estimate comes from the [`Estimator`] named by the `estimator` parameter (see
//! [`crate::select`]), built once at start: a missing or corrupt model file, or a build
//! without the `vae` feature, stops the node with an error naming the file and the fix
//! (`estimator: knn` is the fallback without libtorch). `auto` needs to know the fleet: it
//! reads whether there are drones from the `world_sim` section's `drone_starts` and their
//! noise filter from the `drone_camera` section's `noise`, in the same params file. Which
//! snapshot cells are exact measurements (kept with `keep_measured`) follows each snapshot's
//! `noise_filter`, and for a fish-eye that section's `fisheye_side`. The mean
//! goes on `/importance_estimate` (+ `/grid`, `/image`), the standard deviation, when the
//! estimator gives one, on `/importance_estimate/stddev`. An estimate that fails at run time
//! (or is not finite) is logged and counted, and the last good one is published again: the
//! node never publishes NaN. With `estimator: miopic` the estimate is the miopic map.
//!
//! **With `use_sim_time`** (the simulated fleet) the node runs in lockstep: it holds the
//! samples and snapshots of each state until the world's `/world/event` for that stamp says
//! they are all there, then ingests them in the headless order (every ASV sample of the event in
//! ASV order, then each drone's snapshot in drone order) and publishes one estimate stamped
//! with the state. **Without it** (a real fleet, wall time) every valid sample or snapshot is
//! ingested on arrival and the estimate is republished at most every 100 ms while it changes.
//!
//! Every message is checked at the edge: agent id matching its topic, cell on the map and on
//! water, position inside that cell, finite values in `[0, 1]`, snapshot side equal to the
//! camera's. A refused message is logged and counted and never touches the maps.
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures::stream::{select_all, LocalBoxStream, StreamExt};
use hetpatrol_grid::{Cell, Georeference, GridMap, Patch, Sample};
use hetpatrol_msgs::builtin_interfaces::Time;
use hetpatrol_msgs::hetpatrol_msgs::{
    DroneSnapshot, WaterSample, WorldEvent, SNAPSHOT_TOPIC, WATER_SAMPLE_TOPIC, WORLD_EVENT_TOPIC,
};
use hetpatrol_msgs::nav_msgs::{OccupancyGrid, IMPORTANCE_ESTIMATE_GRID_TOPIC};
use hetpatrol_msgs::sensor_msgs::{Image, IMPORTANCE_ESTIMATE_IMAGE_TOPIC};
use hetpatrol_msgs::std_msgs::{
    Float32MultiArray, IMPORTANCE_ESTIMATE_STDDEV_TOPIC, IMPORTANCE_ESTIMATE_TOPIC,
};
use hetpatrol_msgs::topics::{asv_id, drone_id, vehicle_topic};
use hetpatrol_shell::convert::{self, Reject};
use hetpatrol_shell::ros2_client::{MessageInfo, Publisher, ReadError};
use hetpatrol_shell::{publish, qos, Error, NodeSetup};

use crate::select::{self, FleetInfo};
use crate::{Estimate, Estimator, EstimatorParams, Measurement, Miopic, Observations};

/// A water sample message as a core [`Sample`], checked against the map and the topic's ASV.
///
/// # Errors
/// The first fault, as a [`Reject`].
pub fn sample_from_msg(
    map: &GridMap,
    georef: &Georeference,
    msg: &WaterSample,
    agent_id: &str,
) -> Result<Sample, Reject> {
    msg.validate_in_grid(map.rows(), map.cols())?;
    if msg.agent_id != agent_id {
        return Err(Reject::UnknownAgent {
            expected: agent_id.to_owned(),
            found: msg.agent_id.clone(),
        });
    }
    let cell = Cell::new(msg.row, msg.col);
    if !map.is_water(cell) {
        return Err(Reject::NotWater(cell));
    }
    let at = convert::point_cell(georef, &msg.position)?;
    if at != cell {
        return Err(Reject::PositionMismatch {
            x: msg.position.x,
            y: msg.position.y,
            cell,
        });
    }
    if !(0.0..=1.0).contains(&msg.value) {
        return Err(Reject::OutOfRange {
            field: "value",
            value: f64::from(msg.value),
        });
    }
    Ok(Sample {
        cell,
        value: msg.value,
    })
}

/// The samples and snapshots of one state, gathered until the state is complete.
#[derive(Clone, Debug, Default)]
struct Gathered {
    /// Per ASV: `(sequence, sample)`.
    samples: Vec<Vec<(u32, Sample)>>,
    /// Per drone, with whether it is exact.
    snapshots: Vec<Option<(Patch, Measurement)>>,
}

/// The lockstep bookkeeping, apart from DDS: states and their data by stamp.
#[derive(Debug)]
pub struct Lockstep {
    n_asv: usize,
    n_drone: usize,
    states: BTreeMap<Time, WorldEvent>,
    data: BTreeMap<Time, Gathered>,
    last: Option<Time>,
    samples: Vec<Sample>,
}

impl Lockstep {
    /// Bookkeeping for a fleet of this size.
    pub fn new(n_asv: usize, n_drone: usize) -> Lockstep {
        Lockstep {
            n_asv,
            n_drone,
            states: BTreeMap::new(),
            data: BTreeMap::new(),
            last: None,
            samples: Vec::new(),
        }
    }

    fn gathered(&mut self, stamp: Time) -> &mut Gathered {
        let (a, d) = (self.n_asv, self.n_drone);
        self.data.entry(stamp).or_insert_with(|| Gathered {
            samples: vec![Vec::new(); a],
            snapshots: vec![None; d],
        })
    }

    fn stale(&self, stamp: Time) -> Result<(), Reject> {
        match self.last {
            Some(l) if stamp <= l => Err(Reject::Stale {
                expected: l,
                found: stamp,
            }),
            _ => Ok(()),
        }
    }

    /// A state from the world.
    ///
    /// # Errors
    /// [`Reject`] for an inconsistent state, one of another fleet size, or an old one.
    pub fn state(&mut self, ev: WorldEvent) -> Result<(), Reject> {
        ev.check().map_err(|e| Reject::Refused(e.to_string()))?;
        if ev.asvs() != self.n_asv || ev.drones() != self.n_drone {
            return Err(Reject::WrongShape {
                what: "fleet",
                expected: format!("{} ASVs, {} drones", self.n_asv, self.n_drone),
                found: format!("{} ASVs, {} drones", ev.asvs(), ev.drones()),
            });
        }
        self.stale(ev.header.stamp)?;
        self.states.insert(ev.header.stamp, ev);
        Ok(())
    }

    /// A checked sample of ASV `k` for state `stamp`.
    ///
    /// # Errors
    /// [`Reject::Stale`] for a state already ingested.
    pub fn sample(
        &mut self,
        k: usize,
        stamp: Time,
        sequence: u32,
        s: Sample,
    ) -> Result<(), Reject> {
        self.stale(stamp)?;
        self.gathered(stamp).samples[k].push((sequence, s));
        Ok(())
    }

    /// A checked snapshot of drone `k` for state `stamp`.
    ///
    /// # Errors
    /// [`Reject::Stale`] for a state already ingested.
    pub fn snapshot(
        &mut self,
        k: usize,
        stamp: Time,
        p: Patch,
        kind: Measurement,
    ) -> Result<(), Reject> {
        self.stale(stamp)?;
        self.gathered(stamp).snapshots[k] = Some((p, kind));
        Ok(())
    }

    /// Ingests the oldest state if everything it announced has arrived; returns it.
    pub fn step(&mut self, map: &GridMap, obs: &mut Observations) -> Option<WorldEvent> {
        let (&stamp, ev) = self.states.iter().next()?;
        let empty = Gathered {
            samples: vec![Vec::new(); self.n_asv],
            snapshots: vec![None; self.n_drone],
        };
        let g = self.data.get(&stamp).unwrap_or(&empty);
        let want = |k: usize| {
            if ev.asv_moved {
                ev.asv_samples[k] as usize
            } else {
                0
            }
        };
        let complete = (0..self.n_asv).all(|k| g.samples[k].len() >= want(k))
            && (0..self.n_drone).all(|k| !ev.drone_captured[k] || g.snapshots[k].is_some());
        if !complete {
            return None;
        }
        if ev.asv_moved {
            self.samples.clear();
            for k in 0..self.n_asv {
                let mut s = g.samples[k].clone();
                s.sort_by_key(|(seq, _)| *seq);
                self.samples
                    .extend(s.into_iter().take(want(k)).map(|(_, s)| s));
            }
            obs.ingest_samples(map, &self.samples);
        }
        for k in 0..self.n_drone {
            if ev.drone_captured[k] {
                if let Some((p, kind)) = &g.snapshots[k] {
                    obs.ingest_snapshot(map, p, *kind);
                }
            }
        }
        self.data.remove(&stamp);
        let ev = self.states.remove(&stamp)?;
        self.last = Some(stamp);
        // Anything older than the state just ingested can never complete.
        self.data = self.data.split_off(&stamp);
        Some(ev)
    }
}

/// The `drone_camera` parameters the estimator needs: the noise filter (for `estimator:
/// auto`/`vae`) and the fish-eye's sharp side (which snapshot cells are exact).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct DroneSection {
    noise: String,
    /// Which snapshot cells a fish-eye leaves exact.
    fisheye_side: usize,
}

impl Default for DroneSection {
    fn default() -> Self {
        DroneSection {
            noise: "nonoise".to_owned(),
            fisheye_side: 5,
        }
    }
}

impl hetpatrol_params::Validate for DroneSection {
    fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
        Ok(())
    }
}

/// The estimator and its last good estimate.
struct Estimating {
    estimator: Box<dyn Estimator>,
    last: Estimate,
    errors: u64,
}

impl Estimating {
    fn new(estimator: Box<dyn Estimator>, obs: &Observations, map: &GridMap) -> Estimating {
        // The fallback before any good estimate: the (finite) miopic map.
        let mut miopic = Miopic;
        let last = miopic.estimate(obs, map).unwrap_or_else(|_| Estimate {
            mean: vec![0.0; map.rows() * map.cols()],
            std: None,
        });
        Estimating {
            estimator,
            last,
            errors: 0,
        }
    }

    /// A fresh estimate, or the last good one if this one fails or is not finite.
    fn estimate(&mut self, obs: &Observations, map: &GridMap, node: &str) -> &Estimate {
        match self
            .estimator
            .estimate(obs, map)
            .map_err(|e| e.to_string())
            .and_then(|e| checked(e, map))
        {
            Ok(e) => self.last = e,
            Err(why) => {
                self.errors += 1;
                tracing::warn!(
                    node = %node,
                    estimator = %self.estimator.name(),
                    errors = self.errors,
                    "estimate failed, keeping the last good one: {why}"
                );
            }
        }
        &self.last
    }
}

/// `e` if it has the map's shape and is finite (mean in [0, 1], std non-negative).
fn checked(mut e: Estimate, map: &GridMap) -> Result<Estimate, String> {
    let n = map.rows() * map.cols();
    if e.mean.len() != n || e.std.as_ref().is_some_and(|s| s.len() != n) {
        return Err(format!("estimate of the wrong size (want {n} cells)"));
    }
    if e.mean.iter().any(|v| !v.is_finite()) {
        return Err("non-finite mean".to_owned());
    }
    if e.std.iter().flatten().any(|v| !v.is_finite() || *v < 0.0) {
        return Err("non-finite or negative standard deviation".to_owned());
    }
    for (v, &w) in e.mean.iter_mut().zip(map.water_mask()) {
        *v = if w { v.clamp(0.0, 1.0) } else { 0.0 };
    }
    if let Some(s) = &mut e.std {
        for (v, &w) in s.iter_mut().zip(map.water_mask()) {
            if !w {
                *v = 0.0;
            }
        }
    }
    Ok(e)
}

enum Input {
    Event(Result<(WorldEvent, MessageInfo), ReadError>),
    Sample(usize, Result<(WaterSample, MessageInfo), ReadError>),
    Snapshot(usize, Result<(DroneSnapshot, MessageInfo), ReadError>),
    Tick,
}

struct Outputs {
    array: Publisher<Float32MultiArray>,
    grid: Publisher<OccupancyGrid>,
    image: Publisher<Image>,
    stddev: Publisher<Float32MultiArray>,
}

impl Outputs {
    fn publish(
        &self,
        map: &GridMap,
        georef: &Georeference,
        est: &Estimate,
        stamp: Time,
    ) -> Result<(), Error> {
        let estimate = &est.mean;
        if let Some(std) = &est.std {
            publish(
                &self.stddev,
                IMPORTANCE_ESTIMATE_STDDEV_TOPIC,
                convert::grid_array(map, std)?,
            )?;
        }
        publish(
            &self.array,
            IMPORTANCE_ESTIMATE_TOPIC,
            convert::grid_array(map, estimate)?,
        )?;
        publish(
            &self.grid,
            IMPORTANCE_ESTIMATE_GRID_TOPIC,
            convert::field_grid(map, georef, estimate, stamp),
        )?;
        publish(
            &self.image,
            IMPORTANCE_ESTIMATE_IMAGE_TOPIC,
            convert::field_image(map, estimate, stamp),
        )
    }
}

fn wall_stamp() -> Time {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    Time::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(0)).unwrap_or(Time::ZERO)
}

/// Runs the estimator until the world's last state (with sim time) or shutdown; returns
/// the observations it ended with.
///
/// # Errors
/// Setup failures or DDS errors.
pub fn run(setup: &NodeSetup) -> Result<Observations, Error> {
    let params: EstimatorParams = setup.node_params("estimator")?;
    let world: hetpatrol_shell::WorldSection = setup.params.node("world_sim", "")?;
    let cell = world.cell_size_or_default();
    let map: Arc<GridMap> = convert::load_map(&world.map_file, cell)?;
    let georef = convert::georeference(&map, cell)?;
    let mut obs = params
        .observations(&map)
        .map_err(|e| Error::Setup(e.to_string()))?;
    let drone: DroneSection = setup.params.node("drone_camera", "")?;
    let fisheye_side = drone.fisheye_side;
    let fleet = FleetInfo {
        has_drones: !world.drone_starts.is_empty(),
        noise: drone.noise,
    };
    let (estimator, fallback) =
        select::build(&params, &fleet).map_err(|e| Error::Setup(e.to_string()))?;
    if let Some(why) = &fallback {
        tracing::warn!("{why}");
    }
    let mut est = Estimating::new(estimator, &obs, &map);
    let side = params.influence_side;
    let lockstep_mode = setup.use_sim_time();
    let (n_asv, n_drone) = (world.asv_starts.len(), world.drone_starts.len());

    let mut node = setup.node()?;
    let rejects = node.rejects().clone();
    let name = node.name().to_owned();
    let out = Outputs {
        array: node.publisher(IMPORTANCE_ESTIMATE_TOPIC, qos::map())?,
        grid: node.publisher(IMPORTANCE_ESTIMATE_GRID_TOPIC, qos::map())?,
        image: node.publisher(IMPORTANCE_ESTIMATE_IMAGE_TOPIC, qos::map())?,
        stddev: node.publisher(IMPORTANCE_ESTIMATE_STDDEV_TOPIC, qos::map())?,
    };
    let sensor_qos = if lockstep_mode {
        qos::sensor()
    } else {
        qos::sensor_best_effort()
    };
    let topic = |id: &str, rel: &str| {
        vehicle_topic(id, rel).map_err(|e| Error::Setup(format!("topic name: {e}")))
    };
    let asv_ids: Vec<String> = (0..n_asv).map(asv_id).collect();
    let drone_ids: Vec<String> = (0..n_drone).map(drone_id).collect();
    let mut sample_subs = Vec::new();
    let mut sample_topics = Vec::new();
    for id in &asv_ids {
        let t = topic(id, WATER_SAMPLE_TOPIC)?;
        sample_subs.push(node.subscription::<WaterSample>(&t, sensor_qos.clone())?);
        sample_topics.push(node.resolve(&t));
    }
    let mut snap_subs = Vec::new();
    let mut snap_topics = Vec::new();
    for id in &drone_ids {
        let t = topic(id, SNAPSHOT_TOPIC)?;
        snap_subs.push(node.subscription::<DroneSnapshot>(&t, sensor_qos.clone())?);
        snap_topics.push(node.resolve(&t));
    }
    let event_sub = if lockstep_mode {
        Some(node.subscription::<WorldEvent>(WORLD_EVENT_TOPIC, qos::map())?)
    } else {
        None
    };
    let mut streams: Vec<LocalBoxStream<'_, Input>> = Vec::new();
    for (k, s) in sample_subs.iter().enumerate() {
        streams.push(
            s.async_stream()
                .map(move |r| Input::Sample(k, r))
                .boxed_local(),
        );
    }
    for (k, s) in snap_subs.iter().enumerate() {
        streams.push(
            s.async_stream()
                .map(move |r| Input::Snapshot(k, r))
                .boxed_local(),
        );
    }
    if let Some(s) = &event_sub {
        streams.push(s.async_stream().map(Input::Event).boxed_local());
    }
    streams.push(
        smol::Timer::interval(Duration::from_millis(50))
            .map(|_| Input::Tick)
            .boxed_local(),
    );
    let mut inputs = select_all(streams);
    if !lockstep_mode {
        out.publish(&map, &georef, est.estimate(&obs, &map, &name), wall_stamp())?;
    }
    tracing::info!(node = %name, estimator = %est.estimator.name(), lockstep = lockstep_mode, asvs = n_asv, drones = n_drone, "estimator ready");

    let mut lock = Lockstep::new(n_asv, n_drone);
    let mut dirty = false;
    let mut last_publish = Instant::now();
    let result: Result<(), Error> = smol::block_on(async {
        while let Some(input) = inputs.next().await {
            match input {
                Input::Tick => {
                    if setup.shutdown.requested() {
                        return Ok(());
                    }
                    if dirty && last_publish.elapsed() >= Duration::from_millis(100) {
                        out.publish(&map, &georef, est.estimate(&obs, &map, &name), wall_stamp())?;
                        dirty = false;
                        last_publish = Instant::now();
                    }
                    continue;
                }
                Input::Sample(k, Ok((msg, _))) => {
                    let r = sample_from_msg(&map, &georef, &msg, &asv_ids[k]).and_then(|s| {
                        if lockstep_mode {
                            lock.sample(k, msg.header.stamp, msg.sequence, s)
                        } else {
                            obs.ingest_samples(&map, &[s]);
                            dirty = true;
                            Ok(())
                        }
                    });
                    if let Err(r) = r {
                        rejects.reject(&name, &sample_topics[k], r.kind(), &r);
                    }
                }
                Input::Snapshot(k, Ok((msg, _))) => {
                    let r =
                        convert::patch_from_msg(&map, &msg, &drone_ids[k], side).and_then(|p| {
                            let kind = Measurement::of_filter(&msg.noise_filter, fisheye_side);
                            if lockstep_mode {
                                lock.snapshot(k, msg.header.stamp, p, kind)
                            } else {
                                obs.ingest_snapshot(&map, &p, kind);
                                dirty = true;
                                Ok(())
                            }
                        });
                    if let Err(r) = r {
                        rejects.reject(&name, &snap_topics[k], r.kind(), &r);
                    }
                }
                Input::Event(Ok((ev, _))) => {
                    if let Err(r) = lock.state(ev) {
                        if !matches!(r, Reject::Stale { .. }) {
                            rejects.reject(&name, WORLD_EVENT_TOPIC, r.kind(), &r);
                        }
                    }
                }
                Input::Event(Err(e)) | Input::Sample(_, Err(e)) | Input::Snapshot(_, Err(e)) => {
                    rejects.reject(&name, "(input)", "undecodable", &e);
                }
            }
            while let Some(ev) = lock.step(&map, &mut obs) {
                out.publish(
                    &map,
                    &georef,
                    est.estimate(&obs, &map, &name),
                    ev.header.stamp,
                )?;
                if ev.done {
                    // Let the last estimate reach the coordinator before leaving.
                    smol::Timer::after(Duration::from_millis(300)).await;
                    return Ok(());
                }
            }
        }
        Ok(())
    });
    drop(inputs);
    if est.errors > 0 {
        tracing::warn!(node = %name, errors = est.errors, "estimates that failed (the last good one was kept)");
    }
    result?;
    Ok(obs)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use hetpatrol_msgs::geometry_msgs::Point;
    use hetpatrol_msgs::std_msgs::Header;

    fn setup() -> (GridMap, Georeference) {
        let map = GridMap::from_text("1 1 1\n1 0 1\n").unwrap();
        let g = convert::georeference(&map, 10.0).unwrap();
        (map, g)
    }

    fn sample(g: &Georeference, row: i32, col: i32, value: f32) -> WaterSample {
        WaterSample {
            header: Header::map(Time { sec: 1, nanosec: 0 }),
            agent_id: "asv_0".into(),
            row,
            col,
            position: convert::cell_point(g, Cell::new(row, col)),
            value,
            sequence: 0,
        }
    }

    #[test]
    fn samples_translate_and_bad_ones_are_rejected() {
        let (map, g) = setup();
        assert_eq!(
            sample_from_msg(&map, &g, &sample(&g, 0, 2, 0.5), "asv_0"),
            Ok(Sample {
                cell: Cell::new(0, 2),
                value: 0.5
            })
        );
        let kind = |m: WaterSample| sample_from_msg(&map, &g, &m, "asv_0").unwrap_err().kind();
        assert_eq!(kind(sample(&g, 1, 1, 0.5)), "not_water");
        assert_eq!(kind(sample(&g, 5, 1, 0.5)), "off_map");
        assert_eq!(kind(sample(&g, -1, 1, 0.5)), "off_map");
        assert_eq!(kind(sample(&g, 0, 0, f32::NAN)), "non_finite");
        assert_eq!(kind(sample(&g, 0, 0, 7.0)), "out_of_range");
        let mut other = sample(&g, 0, 0, 0.5);
        other.agent_id = "asv_9".into();
        assert_eq!(kind(other), "unknown_agent");
        let mut moved = sample(&g, 0, 0, 0.5);
        moved.position = Point {
            x: 25.0,
            y: 15.0,
            z: 0.0,
        };
        assert_eq!(kind(moved), "position_mismatch");
        let mut far = sample(&g, 0, 0, 0.5);
        far.position.x = -500.0;
        assert_eq!(kind(far), "off_map");
        let mut frame = sample(&g, 0, 0, 0.5);
        frame.header.frame_id = "odom".into();
        assert_eq!(kind(frame), "malformed");
    }

    #[test]
    fn lockstep_waits_for_the_whole_event_and_keeps_the_headless_order() {
        let (map, _) = setup();
        let mut obs = EstimatorParams {
            influence_side: 3,
            ..EstimatorParams::default()
        }
        .observations(&map)
        .unwrap();
        let t = Time { sec: 1, nanosec: 0 };
        let mut lock = Lockstep::new(2, 1);
        let ev = WorldEvent {
            header: Header::map(t),
            event_count: 1,
            asv_moved: true,
            asv_rows: vec![0, 0],
            asv_cols: vec![0, 2],
            asv_samples: vec![1, 1],
            sample_rows: vec![0, 0],
            sample_cols: vec![0, 2],
            drone_rows: vec![0],
            drone_cols: vec![1],
            drone_captured: vec![true],
            drone_waiting: vec![true],
            ..WorldEvent::default()
        };
        // The snapshot arrives first, then the state, then the samples.
        let patch = Patch {
            centre: Cell::new(0, 1),
            side: 3,
            values: vec![0.9; 9],
            valid: vec![true; 9],
        };
        lock.snapshot(0, t, patch, Measurement::Exact).unwrap();
        lock.state(ev).unwrap();
        lock.sample(
            1,
            t,
            0,
            Sample {
                cell: Cell::new(0, 2),
                value: 0.2,
            },
        )
        .unwrap();
        assert!(
            lock.step(&map, &mut obs).is_none(),
            "asv_0's sample is missing"
        );
        lock.sample(
            0,
            t,
            0,
            Sample {
                cell: Cell::new(0, 0),
                value: 0.1,
            },
        )
        .unwrap();
        assert!(lock.step(&map, &mut obs).is_some());
        // The snapshot overwrote the samples, as in the headless bus.
        assert_eq!(obs.miopic()[0], 0.9);
        assert_eq!(obs.miopic()[2], 0.9);
        assert!(
            obs.exact()[2],
            "an unfiltered snapshot stays exact through the lockstep"
        );
        assert_eq!(
            lock.sample(
                0,
                t,
                1,
                Sample {
                    cell: Cell::new(0, 0),
                    value: 0.1
                }
            )
            .unwrap_err()
            .kind(),
            "stale"
        );
    }
}
