/*!
Every topic of the suite, with its message type, scope and QoS class, and the helpers for
per-vehicle names. This module is the one owner of topic names: nodes name a topic by its
[`Topic`] constant, never by a string.

| topic | type | publisher | QoS |
|---|---|---|---|
| `/clock` | `rosgraph_msgs/Clock` | world | clock |
| `/map` | `nav_msgs/OccupancyGrid` | world (or a map server) | map |
| `/map/datum` | `hetpatrol_msgs/MapDatum` | world | map |
| `/world/ground_truth` | `std_msgs/Float32MultiArray` | world (sim only, for evaluation) | map |
| `/lockstep/tick` | `hetpatrol_msgs/LockstepTick` | world (sim lockstep only) | map |
| `/tf` | `tf2_msgs/TFMessage` | vehicles (the world for simulated ones) | tf |
| `/importance_estimate` | `std_msgs/Float32MultiArray` | estimator | map |
| `/importance_estimate/stddev` | `std_msgs/Float32MultiArray` | estimator | map |
| `/importance_estimate/grid` | `nav_msgs/OccupancyGrid` | estimator | map |
| `/importance_estimate/image` | `sensor_msgs/Image` (`32FC1`, stamped twin) | estimator | map |
| `/idleness/asv` | `std_msgs/Float32MultiArray` | coordinator | map |
| `/idleness/total` | `std_msgs/Float32MultiArray` | coordinator | map |
| `/idleness/asv/image` | `sensor_msgs/Image` (`32FC1`, stamped twin) | coordinator | map |
| `/idleness/total/image` | `sensor_msgs/Image` (`32FC1`, stamped twin) | coordinator | map |
| `/idleness/asv/grid` | `nav_msgs/OccupancyGrid` | coordinator | map |
| `/idleness/total/grid` | `nav_msgs/OccupancyGrid` | coordinator | map |
| `/fleet/metrics` | `hetpatrol_msgs/FleetMetrics` | coordinator | map |
| `/diagnostics` | `diagnostic_msgs/DiagnosticArray` | every node, once a second | event |
| `/fleet/markers` | `visualization_msgs/MarkerArray` | monitor: vehicles, labels, trails, camera squares, goals | map |
| `<vehicle>/pose` | `geometry_msgs/PoseStamped` | vehicle | sensor |
| `<vehicle>/fix` | `sensor_msgs/NavSatFix` | vehicle | sensor |
| `asv_k/water_sample` | `hetpatrol_msgs/WaterSample` | ASV | sensor |
| `drone_k/capture` | `hetpatrol_msgs/DroneSnapshot` | world (sim): the raw capture | sensor |
| `drone_k/snapshot` | `hetpatrol_msgs/DroneSnapshot` | drone: the filtered capture | sensor |
| `<vehicle>/goal` | `geometry_msgs/PoseStamped` | planner: its goal in `map` | command |
| `<vehicle>/path` | `nav_msgs/Path` | monitor: the vehicle's track | map |
| `<vehicle>/goal/fix` | `sensor_msgs/NavSatFix` | planner: the same goal in WGS-84, for autopilots that take lat/lon | command |
| `<vehicle>/claim` | `hetpatrol_msgs/GoalClaim` | planner: its goal and promised reward for the fleet (1 s heartbeat) | command |
| `<vehicle>/reward` | `hetpatrol_msgs/AgentReward` | coordinator | event |
| `<vehicle>/mavros/global_position/global` | `sensor_msgs/NavSatFix` | MAVROS (bridge input) | sensor best effort |
| `<vehicle>/mavros/setpoint_raw/global` | `mavros_msgs/GlobalPositionTarget` | MAVROS bridge (its output) | command |

The QoS classes ([`QosClass`]):

| class | reliability | durability | history | used for |
|---|---|---|---|---|
| clock | best effort | volatile | keep last 1 | `/clock`, as rcl's own clock subscription |
| map | reliable | transient local | keep last 1 | latched state: maps, grids, datum, metrics, ticks |
| tf | reliable | transient local | keep last 100 | `/tf`: every state's poses must reach every listener |
| sensor | reliable | transient local | keep last 1000 | vehicle data; the publisher's QoS, which best-effort subscribers also match; a node that starts late or restarts recovers the history |
| sensor best effort | best effort | volatile | keep last 64 | subscriptions that must match best-effort publishers, such as MAVROS |
| command | reliable | transient local | keep last 1 (readers 256) | goals and claims: only each sender's newest matters, and a late joiner must still get it |
| event | reliable | volatile | keep last 16 | per-event notices: rewards, diagnostics |

A subscriber stricter than its publisher never matches (REP-2003): map, tf and command
subscribers ask for transient local to get the last message on joining; sensor subscribers may
be reliable or best effort.

Per-vehicle names are relative (`pose`, `water_sample`) and resolve in the vehicle's namespace,
which is its agent id: [`WATER_SAMPLE`]`.for_agent("asv_0")` is `/asv_0/water_sample`. A real
vehicle publishing under its own namespace then needs no remapping.
*/

use std::fmt;
use std::marker::PhantomData;

use crate::diagnostic_msgs::DiagnosticArray;
use crate::geometry_msgs::PoseStamped;
use crate::hetpatrol_msgs::{
    AgentReward, DroneSnapshot, FleetMetrics, GoalClaim, LockstepTick, MapDatum, WaterSample,
};
use crate::mavros_msgs::GlobalPositionTarget;
use crate::nav_msgs::{OccupancyGrid, Path};
use crate::rosgraph_msgs::Clock;
use crate::sensor_msgs::{Image, NavSatFix};
use crate::std_msgs::Float32MultiArray;
use crate::tf2_msgs::TFMessage;
use crate::visualization_msgs::MarkerArray;
use crate::{MsgError, RosType};

/// Namespace prefix of the ASVs: `asv_0`, `asv_1`, …
pub const ASV_PREFIX: &str = "asv_";
/// Namespace prefix of the drones: `drone_0`, …
pub const DRONE_PREFIX: &str = "drone_";

/// The agent id (and namespace token) of ASV `k`.
pub fn asv_id(k: usize) -> String {
    format!("{ASV_PREFIX}{k}")
}

/// The agent id (and namespace token) of drone `k`.
pub fn drone_id(k: usize) -> String {
    format!("{DRONE_PREFIX}{k}")
}

/// Checks that `id` can be a ROS namespace token: an ASCII letter, then ASCII letters, digits
/// or single underscores (ROS 2 reserves `__`).
///
/// # Errors
/// [`MsgError::EmptyAgentId`] or [`MsgError::InvalidAgentId`].
pub fn validate_agent_id(id: &str) -> Result<(), MsgError> {
    let mut chars = id.chars();
    let Some(first) = chars.next() else {
        return Err(MsgError::EmptyAgentId);
    };
    let ok = first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !id.contains("__");
    if ok {
        Ok(())
    } else {
        Err(MsgError::InvalidAgentId(id.to_owned()))
    }
}

/// The absolute name of a per-vehicle topic: `/<agent_id>/<relative>`.
///
/// # Errors
/// An invalid agent id, or [`MsgError::InvalidRelativeTopic`] for an empty or absolute
/// (`/`-leading) or `/`-trailing `relative`.
pub fn vehicle_topic(agent_id: &str, relative: &str) -> Result<String, MsgError> {
    validate_agent_id(agent_id)?;
    if relative.is_empty() || relative.starts_with('/') || relative.ends_with('/') {
        return Err(MsgError::InvalidRelativeTopic(relative.to_owned()));
    }
    Ok(format!("/{agent_id}/{relative}"))
}

/// The vehicle's body frame (REP-105 `base_link`), namespaced: `asv_0/base_link`.
///
/// # Errors
/// An invalid agent id.
pub fn base_link_frame(agent_id: &str) -> Result<String, MsgError> {
    validate_agent_id(agent_id)?;
    Ok(format!("{agent_id}/base_link"))
}

/// Where a topic lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scope {
    /// One absolute topic for the whole system.
    Global,
    /// Relative, once per ASV namespace.
    Asv,
    /// Relative, once per drone namespace.
    Drone,
    /// Relative, once per vehicle namespace of either kind.
    Vehicle,
}

impl Scope {
    /// The namespaces a topic of this scope has in a fleet of `agent_ids`: `[None]` for a
    /// global topic, else each agent of the scope (ASV ids for [`Scope::Asv`], drone ids for
    /// [`Scope::Drone`], all for [`Scope::Vehicle`]), in the order given.
    pub fn instances(self, agent_ids: &[String]) -> Vec<Option<&str>> {
        let of_scope = |a: &str| match self {
            Scope::Global => false,
            Scope::Vehicle => true,
            Scope::Asv => a.starts_with(ASV_PREFIX),
            Scope::Drone => a.starts_with(DRONE_PREFIX),
        };
        if self == Scope::Global {
            return vec![None];
        }
        agent_ids
            .iter()
            .map(String::as_str)
            .filter(|a| of_scope(a))
            .map(Some)
            .collect()
    }
}

/// Which QoS preset a topic uses (the node shells turn these into DDS QoS). The module docs
/// have the table; [`QosClass::reliability`], [`QosClass::durability`] and [`QosClass::depth`]
/// say the same in code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QosClass {
    /// `/clock`: best effort, volatile, keep last 1, as rcl's clock subscription.
    Clock,
    /// Latched state (maps, grids, the datum, metrics, lockstep ticks): reliable, transient
    /// local, keep last 1 (REP-2003).
    Map,
    /// `/tf`: reliable, transient local, keep last 100 (tf2's own depth: one message per
    /// state must reach every listener, and a listener may fall behind by a few).
    Tf,
    /// Vehicle data: reliable, transient local, keep last 1000 on the publisher; subscribers may
    /// be reliable or best effort.
    Sensor,
    /// Subscriptions that must match best-effort publishers such as MAVROS: best effort,
    /// volatile, keep last 64.
    SensorBestEffort,
    /// Goals and claims: reliable, transient local, keep last 1 on the publisher (a late
    /// joiner gets each vehicle's latest). Subscribers keep more, so that a node that takes
    /// its input late still sees every state's claim in lockstep.
    Command,
    /// Per-event notices (rewards): reliable, volatile, keep last 16.
    Event,
}

/// DDS reliability of a [`QosClass`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reliability {
    /// Samples may be dropped.
    BestEffort,
    /// Samples are resent until acknowledged.
    Reliable,
}

/// DDS durability of a [`QosClass`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Durability {
    /// Late joiners get nothing published before they matched.
    Volatile,
    /// Late joiners get the publisher's history (up to its depth).
    TransientLocal,
}

impl QosClass {
    /// Every class, in declaration order.
    pub const ALL: [QosClass; 7] = [
        QosClass::Clock,
        QosClass::Map,
        QosClass::Tf,
        QosClass::Sensor,
        QosClass::SensorBestEffort,
        QosClass::Command,
        QosClass::Event,
    ];

    /// Reliability of the class.
    pub const fn reliability(self) -> Reliability {
        match self {
            QosClass::Clock | QosClass::SensorBestEffort => Reliability::BestEffort,
            QosClass::Map
            | QosClass::Tf
            | QosClass::Sensor
            | QosClass::Command
            | QosClass::Event => Reliability::Reliable,
        }
    }

    /// Durability of the class.
    pub const fn durability(self) -> Durability {
        match self {
            QosClass::Clock | QosClass::SensorBestEffort | QosClass::Event => Durability::Volatile,
            QosClass::Map | QosClass::Tf | QosClass::Sensor | QosClass::Command => {
                Durability::TransientLocal
            }
        }
    }

    /// History depth (keep last `depth`).
    pub const fn depth(self) -> usize {
        match self {
            QosClass::Clock | QosClass::Map | QosClass::Command => 1,
            QosClass::Tf => 100,
            QosClass::Sensor => 1000,
            QosClass::SensorBestEffort => 64,
            QosClass::Event => 16,
        }
    }
}

/// A topic carrying messages of type `T`: its name, where it lives and its QoS class.
///
/// The constants of this module are the suite's topics. `T` only ties the name to its message
/// type; `Topic<T>` is `Copy` whatever `T` is.
pub struct Topic<T> {
    /// Absolute name for [`Scope::Global`], relative to the vehicle namespace otherwise.
    pub name: &'static str,
    /// Where the topic lives.
    pub scope: Scope,
    /// Which QoS preset it uses.
    pub qos: QosClass,
    /// How many samples each writer of the topic keeps at most, and may have unacknowledged,
    /// where the topic needs a tighter bound than its class: see [`Topic::retaining`].
    pub retained: Option<usize>,
    _type: PhantomData<fn() -> T>,
}

impl<T> Topic<T> {
    /// A topic named `name` (absolute for [`Scope::Global`], relative otherwise).
    pub const fn new(name: &'static str, scope: Scope, qos: QosClass) -> Self {
        Topic {
            name,
            scope,
            qos,
            retained: None,
            _type: PhantomData,
        }
    }

    /// The topic with writers that keep at most `n` samples.
    ///
    /// A reliable DDS writer keeps what its readers have not acknowledged, and one without any
    /// reader keeps up to its resource limit, however shallow its history: for a view-only
    /// topic of large messages, sent every second whether anyone looks or not, that is most
    /// of a node's memory. A late joiner of such a topic needs only the newest sample, so its
    /// writers keep a few. The same bound is the number of unacknowledged samples after which
    /// a write waits for its readers, so it suits only topics no node of the fleet waits on.
    pub const fn retaining(mut self, n: usize) -> Self {
        self.retained = Some(n);
        self
    }

    /// One absolute topic for the whole system.
    pub const fn global(name: &'static str, qos: QosClass) -> Self {
        Self::new(name, Scope::Global, qos)
    }

    /// The topic's name: absolute for global topics, relative for per-vehicle ones.
    pub const fn name(&self) -> &'static str {
        self.name
    }

    /// The absolute name of a per-vehicle topic for one agent: `/<agent_id>/<name>`.
    ///
    /// The agent's kind is not checked against the scope: an agent id is any namespace token.
    ///
    /// # Errors
    /// [`MsgError::NotVehicleTopic`] for a global topic, or an invalid agent id.
    pub fn for_agent(&self, agent_id: &str) -> Result<String, MsgError> {
        if self.scope == Scope::Global {
            return Err(MsgError::NotVehicleTopic(self.name));
        }
        vehicle_topic(agent_id, self.name)
    }
}

impl<T: RosType> Topic<T> {
    /// The full ROS 2 type name of the messages, e.g. `nav_msgs/msg/OccupancyGrid`.
    pub fn type_name(&self) -> String {
        T::type_name()
    }

    /// The topic as a row of the table, without its type parameter.
    pub const fn spec(&self) -> TopicSpec {
        TopicSpec {
            name: self.name,
            package: T::PACKAGE,
            type_name: T::NAME,
            scope: self.scope,
            qos: self.qos,
        }
    }
}

// By hand, because derives would require `T: Clone` and so on, which message types need not
// be for their topic to be copied.
impl<T> Clone for Topic<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Topic<T> {}

impl<T> PartialEq for Topic<T> {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
            && self.scope == other.scope
            && self.qos == other.qos
            && self.retained == other.retained
    }
}

impl<T> Eq for Topic<T> {}

impl<T> fmt::Debug for Topic<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Topic")
            .field("name", &self.name)
            .field("type", &std::any::type_name::<T>())
            .field("scope", &self.scope)
            .field("qos", &self.qos)
            .field("retained", &self.retained)
            .finish()
    }
}

/// One row of the topic table: a [`Topic`] without its type parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TopicSpec {
    /// Absolute name for [`Scope::Global`], relative otherwise.
    pub name: &'static str,
    /// ROS package of the message type.
    pub package: &'static str,
    /// Message type name inside the package, e.g. `OccupancyGrid`.
    pub type_name: &'static str,
    /// Where the topic lives.
    pub scope: Scope,
    /// Which QoS preset it uses.
    pub qos: QosClass,
}

impl TopicSpec {
    /// The full ROS 2 type name, e.g. `nav_msgs/msg/OccupancyGrid`.
    pub fn ros_type(&self) -> String {
        format!("{}/msg/{}", self.package, self.type_name)
    }
}

/// Samples a writer of a view-only topic keeps ([`Topic::retaining`]): the monitor's paths
/// and markers, up to a thousand poses each and sent every second. Eight seconds of a reader
/// that does not acknowledge before the monitor's writes wait for it.
pub const VIEW_RETAINED: usize = 8;

const fn vehicle<T>(name: &'static str, qos: QosClass) -> Topic<T> {
    Topic::new(name, Scope::Vehicle, qos)
}

// ---- Global topics ------------------------------------------------------------------------

/// Sim time. Owned by the world simulator, which advances it event by event (SYSTEM.md §7);
/// every other node runs with `use_sim_time: true`.
pub const CLOCK: Topic<Clock> = Topic::global("/clock", QosClass::Clock);

/// The navigation grid with its georeference, frame `map`: water free, land and outside
/// occupied (`nav_msgs::OCCUPANCY_*`). Published by the world, or a map server on a real lake.
pub const MAP: Topic<OccupancyGrid> = Topic::global("/map", QosClass::Map);

/// Where the grid lies on Earth ([`MapDatum`]), latched, so that a bridge converts between
/// WGS-84, `map` and cells without the params file. Published by the world.
pub const MAP_DATUM: Topic<MapDatum> = Topic::global("/map/datum", QosClass::Map);

/// Exact ground truth of the simulated lake (`rows`, `cols`), values in `[0, 1]`, land 0.
/// Published by the world simulator only, for evaluation; a real deployment has none.
pub const GROUND_TRUTH: Topic<Float32MultiArray> =
    Topic::global("/world/ground_truth", QosClass::Map);

/// The end of one state in lockstep simulation ([`LockstepTick`]), after all of the state's
/// messages. Published by the world in lockstep mode only.
pub const LOCKSTEP_TICK: Topic<LockstepTick> = Topic::global("/lockstep/tick", QosClass::Map);

/// The transform tree: `map → <agent_id>/base_link` for every vehicle.
pub const TF: Topic<TFMessage> = Topic::global("/tf", QosClass::Tf);

/// The estimator's importance map (mean of the prior samples), (`rows`, `cols`), values in
/// `[0, 1]`, land 0. The canonical input of the planners.
pub const IMPORTANCE_ESTIMATE: Topic<Float32MultiArray> =
    Topic::global("/importance_estimate", QosClass::Map);

/// Standard deviation over the estimator's prior samples, same layout as
/// [`IMPORTANCE_ESTIMATE`].
pub const IMPORTANCE_ESTIMATE_STDDEV: Topic<Float32MultiArray> =
    Topic::global("/importance_estimate/stddev", QosClass::Map);

/// The importance estimate as an occupancy grid for viewing: `round(100 × importance)` on
/// water (`nav_msgs::occupancy_from_fraction`), unknown on land. Lossy; planners read the exact
/// [`IMPORTANCE_ESTIMATE`] instead.
pub const IMPORTANCE_ESTIMATE_GRID: Topic<OccupancyGrid> =
    Topic::global("/importance_estimate/grid", QosClass::Map);

/// The stamped twin of [`IMPORTANCE_ESTIMATE`]: `32FC1`, `height` = rows, `width` = cols,
/// row-major, little-endian, frame `map`, stamped with the event it belongs to.
pub const IMPORTANCE_ESTIMATE_IMAGE: Topic<Image> =
    Topic::global("/importance_estimate/image", QosClass::Map);

/// ASV idleness map w_A (SYSTEM.md §5), (`rows`, `cols`), values in `[0, 1]`, land 0.
/// Published by the coordinator.
pub const ASV_IDLENESS: Topic<Float32MultiArray> = Topic::global("/idleness/asv", QosClass::Map);

/// Total idleness map w_T (SYSTEM.md §5), same layout as [`ASV_IDLENESS`]. Published by the
/// coordinator.
pub const TOTAL_IDLENESS: Topic<Float32MultiArray> =
    Topic::global("/idleness/total", QosClass::Map);

/// The stamped twin of [`ASV_IDLENESS`], laid out as [`IMPORTANCE_ESTIMATE_IMAGE`].
pub const ASV_IDLENESS_IMAGE: Topic<Image> = Topic::global("/idleness/asv/image", QosClass::Map);

/// The stamped twin of [`TOTAL_IDLENESS`], laid out as [`IMPORTANCE_ESTIMATE_IMAGE`].
pub const TOTAL_IDLENESS_IMAGE: Topic<Image> =
    Topic::global("/idleness/total/image", QosClass::Map);

/// [`ASV_IDLENESS`] as an occupancy grid for viewing, laid out as
/// [`IMPORTANCE_ESTIMATE_GRID`] (`round(100 × w_A)` on water, unknown on land).
pub const ASV_IDLENESS_GRID: Topic<OccupancyGrid> =
    Topic::global("/idleness/asv/grid", QosClass::Map);

/// [`TOTAL_IDLENESS`] as an occupancy grid for viewing, laid out as
/// [`IMPORTANCE_ESTIMATE_GRID`].
pub const TOTAL_IDLENESS_GRID: Topic<OccupancyGrid> =
    Topic::global("/idleness/total/grid", QosClass::Map);

/// Fleet metrics after every event ([`FleetMetrics`]). Published by the coordinator.
pub const FLEET_METRICS: Topic<FleetMetrics> = Topic::global("/fleet/metrics", QosClass::Map);

/// The fleet for rviz2: every vehicle's shape, label, trail, camera square and goal
/// (`hetpatrol_monitor::markers`), from the monitor about once a second.
pub const MARKERS: Topic<MarkerArray> =
    Topic::global("/fleet/markers", QosClass::Map).retaining(VIEW_RETAINED);

/// Every node's health once a second: refused messages per topic and reason, message rates,
/// the mode (`hetpatrol_shell::diagnostics`). Volatile, as `diagnostic_updater` publishes it.
pub const DIAGNOSTICS: Topic<DiagnosticArray> = Topic::global("/diagnostics", QosClass::Event);

// ---- Per-vehicle topics (relative to the vehicle namespace) -------------------------------

/// The vehicle's pose in `map` (`/asv_0/pose`), on every move; the world publishes it for
/// simulated vehicles. Its writers keep no more than its history holds
/// ([`Topic::retaining`]): in a simulated fleet no node reads it (planners follow `/tf`), and
/// a writer no reader has matched otherwise keeps RustDDS's 8,192 samples, for each vehicle.
pub const POSE: Topic<PoseStamped> =
    vehicle("pose", QosClass::Sensor).retaining(QosClass::Sensor.depth());

/// The vehicle's GNSS fix (`/asv_0/fix`); simulated vehicles derive it from the map datum.
/// Bounded as [`POSE`] is, for the same reason.
pub const FIX: Topic<NavSatFix> =
    vehicle("fix", QosClass::Sensor).retaining(QosClass::Sensor.depth());

/// Water samples of one ASV (`/asv_0/water_sample`).
pub const WATER_SAMPLE: Topic<WaterSample> =
    Topic::new("water_sample", Scope::Asv, QosClass::Sensor);

/// Raw camera captures of one drone, filter `nonoise` (`/drone_0/capture`). In simulation the
/// world publishes them and the drone's camera node filters them into [`SNAPSHOT`].
pub const CAPTURE: Topic<DroneSnapshot> = Topic::new("capture", Scope::Drone, QosClass::Sensor);

/// Filtered camera snapshots of one drone (`/drone_0/snapshot`).
pub const SNAPSHOT: Topic<DroneSnapshot> = Topic::new("snapshot", Scope::Drone, QosClass::Sensor);

/// The planner's goal for its vehicle, in `map` (`/asv_0/goal`).
pub const GOAL: Topic<PoseStamped> = vehicle("goal", QosClass::Command);

/// A vehicle's track as the monitor saw it (`/asv_0/path`): cell centres in `map`.
pub const PATH: Topic<Path> = vehicle("path", QosClass::Map).retaining(VIEW_RETAINED);

/// The same goal in WGS-84 (`/asv_0/goal/fix`), for autopilots that take latitude/longitude.
pub const GOAL_FIX: Topic<NavSatFix> = vehicle("goal/fix", QosClass::Command);

/// A planner's goal and promised reward for the fleet (`/asv_0/claim`, [`GoalClaim`]), on
/// every decision and again every second as its heartbeat. Each vehicle has its own topic,
/// which every other planner, the world and the coordinator read: a planner never reads the
/// topic it writes.
pub const CLAIM: Topic<GoalClaim> = vehicle("claim", QosClass::Command);

/// Rewards credited to one vehicle (`/asv_0/reward`). Published by the coordinator.
pub const REWARD: Topic<AgentReward> = vehicle("reward", QosClass::Event);

/// MAVROS's global position (`/asv_0/mavros/global_position/global`): the MAVROS bridge's
/// input. MAVROS publishes it best effort, hence the class.
pub const MAVROS_GLOBAL_POSITION: Topic<NavSatFix> =
    vehicle("mavros/global_position/global", QosClass::SensorBestEffort);

/// The MAVROS bridge's output (`/asv_0/mavros/setpoint_raw/global`): the goal as a position
/// target for the autopilot, see [`GlobalPositionTarget::position`].
pub const MAVROS_SETPOINT_GLOBAL: Topic<GlobalPositionTarget> =
    vehicle("mavros/setpoint_raw/global", QosClass::Command);

/// Every topic of the suite.
pub const ALL: &[TopicSpec] = &[
    CLOCK.spec(),
    MAP.spec(),
    MAP_DATUM.spec(),
    GROUND_TRUTH.spec(),
    LOCKSTEP_TICK.spec(),
    TF.spec(),
    IMPORTANCE_ESTIMATE.spec(),
    IMPORTANCE_ESTIMATE_STDDEV.spec(),
    IMPORTANCE_ESTIMATE_GRID.spec(),
    IMPORTANCE_ESTIMATE_IMAGE.spec(),
    ASV_IDLENESS.spec(),
    TOTAL_IDLENESS.spec(),
    ASV_IDLENESS_IMAGE.spec(),
    TOTAL_IDLENESS_IMAGE.spec(),
    ASV_IDLENESS_GRID.spec(),
    TOTAL_IDLENESS_GRID.spec(),
    FLEET_METRICS.spec(),
    DIAGNOSTICS.spec(),
    MARKERS.spec(),
    POSE.spec(),
    FIX.spec(),
    WATER_SAMPLE.spec(),
    CAPTURE.spec(),
    SNAPSHOT.spec(),
    GOAL.spec(),
    PATH.spec(),
    GOAL_FIX.spec(),
    CLAIM.spec(),
    REWARD.spec(),
    MAVROS_GLOBAL_POSITION.spec(),
    MAVROS_SETPOINT_GLOBAL.spec(),
];

#[cfg(test)]
mod tests {
    use super::*;

    /// ROS 2 topic name rules for the names we use: `/`-separated tokens of ASCII
    /// alphanumerics and `_`, no token starting with a digit, no empty token, no `__`.
    fn is_valid_topic(name: &str) -> bool {
        let body = name.strip_prefix('/').unwrap_or(name);
        !body.is_empty()
            && !name.contains("__")
            && body.split('/').all(|token| {
                let mut c = token.chars();
                matches!(c.next(), Some(f) if f.is_ascii_alphabetic() || f == '_')
                    && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
            })
    }

    #[test]
    fn every_topic_name_is_valid_and_scoped_consistently() {
        for t in ALL {
            assert!(
                is_valid_topic(t.name),
                "{:?} is not a valid topic name",
                t.name
            );
            let absolute = t.name.starts_with('/');
            assert_eq!(absolute, t.scope == Scope::Global, "{t:?}");
        }
    }

    #[test]
    fn no_topic_is_listed_twice_for_overlapping_scopes() {
        for (i, a) in ALL.iter().enumerate() {
            for b in &ALL[i + 1..] {
                if a.name != b.name {
                    continue;
                }
                // A name may only be shared by disjoint namespaces.
                let disjoint = matches!(
                    (a.scope, b.scope),
                    (Scope::Asv, Scope::Drone) | (Scope::Drone, Scope::Asv)
                );
                assert!(disjoint, "{a:?} and {b:?} collide");
            }
        }
    }

    #[test]
    fn no_vehicle_namespace_can_shadow_a_global_topic() {
        // `/asv_0/...` and `/drone_0/...` never start like a global topic.
        for t in ALL.iter().filter(|t| t.scope == Scope::Global) {
            let first = t.name.trim_start_matches('/').split('/').next().unwrap();
            assert!(
                !first.starts_with(ASV_PREFIX) && !first.starts_with(DRONE_PREFIX),
                "{t:?}"
            );
        }
    }

    #[test]
    fn table_names_the_expected_topics_with_their_types_and_qos() {
        let row = |name: &str| -> (String, Scope, QosClass) {
            match ALL.iter().find(|t| t.name == name) {
                Some(t) => (t.ros_type(), t.scope, t.qos),
                None => panic!("{name} missing"),
            }
        };
        use QosClass as Q;
        use Scope as S;
        let expected: &[(&str, &str, Scope, QosClass)] = &[
            ("/clock", "rosgraph_msgs/msg/Clock", S::Global, Q::Clock),
            ("/map", "nav_msgs/msg/OccupancyGrid", S::Global, Q::Map),
            (
                "/map/datum",
                "hetpatrol_msgs/msg/MapDatum",
                S::Global,
                Q::Map,
            ),
            (
                "/world/ground_truth",
                "std_msgs/msg/Float32MultiArray",
                S::Global,
                Q::Map,
            ),
            (
                "/lockstep/tick",
                "hetpatrol_msgs/msg/LockstepTick",
                S::Global,
                Q::Map,
            ),
            ("/tf", "tf2_msgs/msg/TFMessage", S::Global, Q::Tf),
            (
                "/importance_estimate",
                "std_msgs/msg/Float32MultiArray",
                S::Global,
                Q::Map,
            ),
            (
                "/importance_estimate/stddev",
                "std_msgs/msg/Float32MultiArray",
                S::Global,
                Q::Map,
            ),
            (
                "/importance_estimate/grid",
                "nav_msgs/msg/OccupancyGrid",
                S::Global,
                Q::Map,
            ),
            (
                "/importance_estimate/image",
                "sensor_msgs/msg/Image",
                S::Global,
                Q::Map,
            ),
            (
                "/idleness/asv",
                "std_msgs/msg/Float32MultiArray",
                S::Global,
                Q::Map,
            ),
            (
                "/idleness/total",
                "std_msgs/msg/Float32MultiArray",
                S::Global,
                Q::Map,
            ),
            (
                "/idleness/asv/image",
                "sensor_msgs/msg/Image",
                S::Global,
                Q::Map,
            ),
            (
                "/idleness/total/image",
                "sensor_msgs/msg/Image",
                S::Global,
                Q::Map,
            ),
            (
                "/idleness/asv/grid",
                "nav_msgs/msg/OccupancyGrid",
                S::Global,
                Q::Map,
            ),
            (
                "/idleness/total/grid",
                "nav_msgs/msg/OccupancyGrid",
                S::Global,
                Q::Map,
            ),
            (
                "/fleet/metrics",
                "hetpatrol_msgs/msg/FleetMetrics",
                S::Global,
                Q::Map,
            ),
            (
                "/diagnostics",
                "diagnostic_msgs/msg/DiagnosticArray",
                S::Global,
                Q::Event,
            ),
            (
                "/fleet/markers",
                "visualization_msgs/msg/MarkerArray",
                S::Global,
                Q::Map,
            ),
            ("path", "nav_msgs/msg/Path", S::Vehicle, Q::Map),
            (
                "pose",
                "geometry_msgs/msg/PoseStamped",
                S::Vehicle,
                Q::Sensor,
            ),
            ("fix", "sensor_msgs/msg/NavSatFix", S::Vehicle, Q::Sensor),
            (
                "water_sample",
                "hetpatrol_msgs/msg/WaterSample",
                S::Asv,
                Q::Sensor,
            ),
            (
                "capture",
                "hetpatrol_msgs/msg/DroneSnapshot",
                S::Drone,
                Q::Sensor,
            ),
            (
                "snapshot",
                "hetpatrol_msgs/msg/DroneSnapshot",
                S::Drone,
                Q::Sensor,
            ),
            (
                "goal",
                "geometry_msgs/msg/PoseStamped",
                S::Vehicle,
                Q::Command,
            ),
            (
                "goal/fix",
                "sensor_msgs/msg/NavSatFix",
                S::Vehicle,
                Q::Command,
            ),
            (
                "claim",
                "hetpatrol_msgs/msg/GoalClaim",
                S::Vehicle,
                Q::Command,
            ),
            (
                "reward",
                "hetpatrol_msgs/msg/AgentReward",
                S::Vehicle,
                Q::Event,
            ),
            (
                "mavros/global_position/global",
                "sensor_msgs/msg/NavSatFix",
                S::Vehicle,
                Q::SensorBestEffort,
            ),
            (
                "mavros/setpoint_raw/global",
                "mavros_msgs/msg/GlobalPositionTarget",
                S::Vehicle,
                Q::Command,
            ),
        ];
        for &(name, ty, scope, qos) in expected {
            assert_eq!(row(name), (ty.to_owned(), scope, qos), "{name}");
        }
        assert_eq!(ALL.len(), expected.len(), "ALL has topics not listed here");
    }

    #[test]
    fn qos_classes_follow_the_module_table() {
        use Durability::{TransientLocal, Volatile};
        use Reliability::{BestEffort, Reliable};
        let table: Vec<_> = QosClass::ALL
            .iter()
            .map(|q| (*q, q.reliability(), q.durability(), q.depth()))
            .collect();
        assert_eq!(
            table,
            [
                (QosClass::Clock, BestEffort, Volatile, 1),
                (QosClass::Map, Reliable, TransientLocal, 1),
                (QosClass::Tf, Reliable, TransientLocal, 100),
                (QosClass::Sensor, Reliable, TransientLocal, 1000),
                (QosClass::SensorBestEffort, BestEffort, Volatile, 64),
                (QosClass::Command, Reliable, TransientLocal, 1),
                (QosClass::Event, Reliable, Volatile, 16),
            ]
        );
    }

    #[test]
    fn typed_topics_resolve_names_and_types() {
        assert_eq!(MAP.name(), "/map");
        assert_eq!(MAP.type_name(), "nav_msgs/msg/OccupancyGrid");
        assert_eq!(TF.type_name(), "tf2_msgs/msg/TFMessage");
        assert_eq!(
            MAVROS_SETPOINT_GLOBAL.type_name(),
            "mavros_msgs/msg/GlobalPositionTarget"
        );
        assert_eq!(
            WATER_SAMPLE.for_agent("asv_1").as_deref(),
            Ok("/asv_1/water_sample")
        );
        assert_eq!(
            GOAL_FIX.for_agent("asv_0").as_deref(),
            Ok("/asv_0/goal/fix")
        );
        assert_eq!(
            MAVROS_GLOBAL_POSITION.for_agent("drone_2").as_deref(),
            Ok("/drone_2/mavros/global_position/global")
        );
        assert_eq!(
            MAP.for_agent("asv_0"),
            Err(MsgError::NotVehicleTopic("/map"))
        );
        assert_eq!(POSE.for_agent(""), Err(MsgError::EmptyAgentId));
        assert_eq!(
            SNAPSHOT.spec(),
            TopicSpec {
                name: "snapshot",
                package: "hetpatrol_msgs",
                type_name: "DroneSnapshot",
                scope: Scope::Drone,
                qos: QosClass::Sensor,
            }
        );
    }

    #[test]
    fn topics_copy_and_compare_without_bounds_on_the_message() {
        /// Neither Clone nor Debug nor PartialEq.
        struct Opaque;
        const OPAQUE: Topic<Opaque> = Topic::global("/opaque", QosClass::Event);
        let a = OPAQUE;
        let b = a;
        assert_eq!(a, b);
        let debug = format!("{a:?}");
        assert!(
            debug.contains("\"/opaque\"") && debug.contains("Opaque"),
            "{debug}"
        );
    }

    #[test]
    fn ids_and_vehicle_topics() {
        assert_eq!(asv_id(0), "asv_0");
        assert_eq!(drone_id(3), "drone_3");
        assert_eq!(
            vehicle_topic(&asv_id(1), WATER_SAMPLE.name).as_deref(),
            Ok("/asv_1/water_sample")
        );
        assert_eq!(base_link_frame("asv_0").as_deref(), Ok("asv_0/base_link"));
        assert_eq!(
            vehicle_topic("asv_0", "/clock"),
            Err(MsgError::InvalidRelativeTopic("/clock".into()))
        );
        assert_eq!(
            vehicle_topic("asv_0", ""),
            Err(MsgError::InvalidRelativeTopic(String::new()))
        );
        assert_eq!(
            vehicle_topic("asv_0", "goal/"),
            Err(MsgError::InvalidRelativeTopic("goal/".into()))
        );
        for t in ALL.iter().filter(|t| t.scope != Scope::Global) {
            let name = vehicle_topic("drone_0", t.name).unwrap();
            assert!(is_valid_topic(&name), "{name}");
        }
    }

    /// The table lines (`|`-started) of the module docs.
    fn doc_table_lines() -> Vec<&'static str> {
        let source = include_str!("topics.rs");
        let docs = match source.split_once("*/") {
            Some((docs, _)) => docs,
            None => panic!("no module docs"),
        };
        docs.lines().filter(|l| l.starts_with('|')).collect()
    }

    #[test]
    fn module_table_lists_every_topic_with_its_type_and_qos() {
        let lines = doc_table_lines();
        for t in ALL {
            let name = match t.scope {
                Scope::Global => t.name.to_owned(),
                Scope::Asv => format!("asv_k/{}", t.name),
                Scope::Drone => format!("drone_k/{}", t.name),
                Scope::Vehicle => format!("<vehicle>/{}", t.name),
            };
            let qos = match t.qos {
                QosClass::Clock => "clock",
                QosClass::Map => "map",
                QosClass::Tf => "tf",
                QosClass::Sensor => "sensor",
                QosClass::SensorBestEffort => "sensor best effort",
                QosClass::Command => "command",
                QosClass::Event => "event",
            };
            let start = format!("| `{name}` | `{}/{}`", t.package, t.type_name);
            let end = format!("| {qos} |");
            assert!(
                lines
                    .iter()
                    .any(|l| l.starts_with(&start) && l.ends_with(&end)),
                "no table row {start} ... {end}"
            );
        }
        let rows = lines.iter().filter(|l| l.starts_with("| `")).count();
        assert_eq!(rows, ALL.len(), "the table has rows for topics not in ALL");
    }

    #[test]
    fn readme_copies_the_module_tables() {
        let readme: Vec<&str> = include_str!("../README.md").lines().collect();
        for line in doc_table_lines() {
            if line.starts_with("| topic |") || line.starts_with("|---") {
                continue;
            }
            // The QoS table's header reads "QoS class" in the README.
            if line.starts_with("| class |") {
                continue;
            }
            assert!(readme.contains(&line), "README.md lacks the row {line}");
        }
    }

    #[test]
    fn a_scope_has_a_namespace_per_vehicle_of_its_kind() {
        let ids: Vec<String> = ["asv_0", "asv_1", "drone_0"].map(str::to_owned).to_vec();
        assert_eq!(Scope::Global.instances(&ids), [None]);
        assert_eq!(Scope::Asv.instances(&ids), [Some("asv_0"), Some("asv_1")]);
        assert_eq!(Scope::Drone.instances(&ids), [Some("drone_0")]);
        assert_eq!(Scope::Vehicle.instances(&ids).len(), 3);
    }

    #[test]
    fn agent_id_rules() {
        assert_eq!(validate_agent_id(""), Err(MsgError::EmptyAgentId));
        for ok in ["asv_0", "drone_12", "Boat"] {
            assert_eq!(validate_agent_id(ok), Ok(()), "{ok}");
        }
        for bad in [
            "0asv", "asv 0", "asv/0", "_asv", "asv__0", "asv-0", "bote_ñ",
        ] {
            assert_eq!(
                validate_agent_id(bad),
                Err(MsgError::InvalidAgentId(bad.into())),
                "{bad}"
            );
        }
    }
}
