//! The `drone_camera` node: one per drone, in namespace `/drone_k`: the camera's noise filter
//! and the flight planner over DDS.
//!
//! | direction | topic | type | QoS |
//! |---|---|---|---|
//! | in | `/world/event` | `hetpatrol_msgs/WorldEvent` | map |
//! | in | `capture` (`/drone_k/capture`) | `hetpatrol_msgs/DroneSnapshot` (raw) | sensor |
//! | out | `snapshot` (`/drone_k/snapshot`) | `hetpatrol_msgs/DroneSnapshot` (filtered) | sensor |
//! | out | `command` (`/drone_k/command`) | `hetpatrol_msgs/DroneCommand` | command |
//!
//! Each raw capture is filtered with [`DroneCamera`] and republished with the same stamp and
//! sequence; whenever a state says this drone owes a command, [`RandomDronePlanner`] (stream
//! `stream_seed(seed, "drone", k)`) picks the next photo cell from the drone's cell in that
//! state.
use std::time::Duration;

use futures::stream::{select_all, LocalBoxStream, StreamExt};
use hetpatrol_grid::{stream_seed, Cell, GridMap, Patch};
use hetpatrol_msgs::hetpatrol_msgs::{
    DroneCommand, DroneSnapshot, WorldEvent, CAPTURE_TOPIC, COMMAND_TOPIC, SNAPSHOT_TOPIC,
    WORLD_EVENT_TOPIC,
};
use hetpatrol_msgs::std_msgs::Header;
use hetpatrol_shell::convert::{self, Reject};
use hetpatrol_shell::ros2_client::{MessageInfo, ReadError};
use hetpatrol_shell::{publish, qos, Error, NodeSetup};

use crate::{DroneCamera, DroneParams, RandomDronePlanner};

/// The filtered snapshot of a raw capture message, for the same stamp and sequence.
///
/// # Errors
/// [`Reject`] for a malformed capture or one of another drone or camera side.
pub fn filter_capture(
    camera: &DroneCamera,
    map: &GridMap,
    msg: &DroneSnapshot,
    agent_id: &str,
    side: usize,
    filter_name: &str,
) -> Result<DroneSnapshot, Reject> {
    let raw = convert::patch_from_msg(map, msg, agent_id, side)?;
    let mut out = Patch {
        centre: raw.centre,
        side: raw.side,
        values: Vec::new(),
        valid: Vec::new(),
    };
    camera.snapshot(&raw, &mut out);
    Ok(convert::snapshot_msg(
        &out,
        agent_id,
        filter_name,
        msg.header.stamp,
        msg.sequence,
    ))
}

/// Drone `k`'s cell in a state.
///
/// # Errors
/// [`Reject`] for an inconsistent state, one without drone `k`, or a drone off the map.
pub fn drone_cell(map: &GridMap, ev: &WorldEvent, k: usize) -> Result<Cell, Reject> {
    ev.check().map_err(|e| Reject::Refused(e.to_string()))?;
    if k >= ev.drones() {
        return Err(Reject::Refused(format!(
            "the world has {} drones, this is drone_{k}",
            ev.drones()
        )));
    }
    let c = Cell::new(ev.drone_rows[k], ev.drone_cols[k]);
    if !map.contains(c) {
        return Err(Reject::OffMap(c));
    }
    Ok(c)
}

/// The drone index of a namespace token `drone_k`.
///
/// # Errors
/// [`Error::Args`] when the namespace is not `/drone_<k>`.
pub fn drone_index(token: &str) -> Result<usize, Error> {
    token
        .strip_prefix(hetpatrol_msgs::topics::DRONE_PREFIX)
        .and_then(|k| k.parse().ok())
        .ok_or_else(|| {
            Error::Args(format!(
                "a drone node runs in namespace /drone_<k>, not {token:?}"
            ))
        })
}

enum Input {
    Event(Result<(WorldEvent, MessageInfo), ReadError>),
    Capture(Result<(DroneSnapshot, MessageInfo), ReadError>),
    Tick,
}

/// Runs drone node `k` (from its namespace) until the world's last state or shutdown.
///
/// # Errors
/// Setup failures or DDS errors.
pub fn run(setup: &NodeSetup) -> Result<(), Error> {
    let agent_id = setup.namespace_token().to_owned();
    let k = drone_index(&agent_id)?;
    let params: DroneParams = setup.node_params("drone_camera")?;
    let world: hetpatrol_shell::WorldSection = setup.params.node("world_sim", "")?;
    let side = if world.influence_side == 0 {
        9
    } else {
        world.influence_side
    };
    let map = convert::load_map(&world.map_file, world.cell_size_m)?;
    let camera = DroneCamera::new(params.filter().map_err(|e| Error::Setup(e.to_string()))?);
    let mut planner = RandomDronePlanner::new(0);
    planner.reset(stream_seed(world.seed, "drone", k as u64));

    let mut node = setup.node()?;
    let rejects = node.rejects().clone();
    let name = node.name().to_owned();
    let snap_pub = node.publisher::<DroneSnapshot>(SNAPSHOT_TOPIC, qos::sensor())?;
    let cmd_pub = node.publisher::<DroneCommand>(COMMAND_TOPIC, qos::command())?;
    let cmd_topic = node.resolve(COMMAND_TOPIC);
    let capture_topic = node.resolve(CAPTURE_TOPIC);
    let events = node.subscription::<WorldEvent>(WORLD_EVENT_TOPIC, qos::map())?;
    let captures = node.subscription::<DroneSnapshot>(CAPTURE_TOPIC, qos::sensor())?;
    let streams: Vec<LocalBoxStream<'_, Input>> = vec![
        events.async_stream().map(Input::Event).boxed_local(),
        captures.async_stream().map(Input::Capture).boxed_local(),
        smol::Timer::interval(Duration::from_millis(50))
            .map(|_| Input::Tick)
            .boxed_local(),
    ];
    let mut inputs = select_all(streams);
    let mut last: Option<u64> = None;
    smol::block_on(async {
        while let Some(input) = inputs.next().await {
            match input {
                Input::Tick => {
                    if setup.shutdown.requested() {
                        return Ok(());
                    }
                }
                Input::Capture(Ok((msg, _))) => {
                    match filter_capture(&camera, &map, &msg, &agent_id, side, &params.noise) {
                        Ok(s) => publish(&snap_pub, SNAPSHOT_TOPIC, s)?,
                        Err(r) => rejects.reject(&name, &capture_topic, r.kind(), &r),
                    }
                }
                Input::Event(Ok((ev, _))) => {
                    if ev.done {
                        // Let the last snapshot reach the estimator before leaving.
                        smol::Timer::after(Duration::from_millis(300)).await;
                        return Ok(());
                    }
                    if last.is_some_and(|l| ev.event_count <= l) {
                        continue;
                    }
                    let cell = match drone_cell(&map, &ev, k) {
                        Ok(c) => c,
                        Err(r) => {
                            rejects.reject(&name, WORLD_EVENT_TOPIC, r.kind(), &r);
                            continue;
                        }
                    };
                    if !ev.drone_waiting[k] {
                        continue;
                    }
                    last = Some(ev.event_count);
                    let target = planner.plan(&map, cell);
                    let msg = DroneCommand {
                        header: Header::map(ev.header.stamp),
                        agent_id: agent_id.clone(),
                        target_row: target.row,
                        target_col: target.col,
                    };
                    publish(&cmd_pub, &cmd_topic, msg)?;
                }
                Input::Event(Err(e)) | Input::Capture(Err(e)) => {
                    rejects.reject(&name, "(input)", "undecodable", &e);
                }
            }
        }
        Ok(())
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::NoiseFilter;
    use hetpatrol_grid::Square;
    use hetpatrol_msgs::builtin_interfaces::Time;

    #[test]
    fn filters_captures_like_the_camera_core() {
        let map = GridMap::from_text(&"1 1 1 1 1\n".repeat(5)).unwrap();
        let field: Vec<f32> = (0..25).map(|v| v as f32 / 25.0).collect();
        let raw = Patch::read(&map, &field, Square::new(3).unwrap(), Cell::new(0, 0));
        let msg = convert::snapshot_msg(&raw, "drone_0", "nonoise", Time { sec: 1, nanosec: 0 }, 7);
        let camera = DroneCamera::new(NoiseFilter::Mean);
        let out = filter_capture(&camera, &map, &msg, "drone_0", 3, "mean").unwrap();
        let mut want = raw.clone();
        camera.snapshot(&raw, &mut want);
        assert_eq!(out.values, want.values);
        assert_eq!(out.noise_filter, "mean");
        assert_eq!((out.sequence, out.header.stamp), (7, msg.header.stamp));
        assert_eq!(
            filter_capture(&camera, &map, &msg, "drone_1", 3, "mean")
                .unwrap_err()
                .kind(),
            "unknown_agent"
        );
        assert_eq!(drone_index("drone_3").unwrap(), 3);
        let ev = WorldEvent {
            drone_rows: vec![9],
            drone_cols: vec![0],
            drone_captured: vec![false],
            drone_waiting: vec![true],
            ..WorldEvent::default()
        };
        assert_eq!(drone_cell(&map, &ev, 0).unwrap_err().kind(), "off_map");
        assert_eq!(drone_cell(&map, &ev, 1).unwrap_err().kind(), "refused");
    }
}
