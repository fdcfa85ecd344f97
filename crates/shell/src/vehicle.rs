/*!
The endpoints a planner node has for its vehicle, whatever the vehicle is: its goal out (in
`map` and in WGS-84, and as a MAVROS setpoint with a `mavros` bridge), its claim out to the
fleet, and, for a bridged vehicle, its pose out on `/tf`, `<ns>/pose` and `<ns>/fix`.

| bridge | the vehicle's pose comes from | the goal goes to |
|---|---|---|
| `sim` | `/tf` (the world publishes it) | `<ns>/goal` |
| `ros` | `<ns>/pose` (map) or `<ns>/fix` (WGS-84), republished on `/tf` | `<ns>/goal`, `<ns>/goal/fix` |
| `mavros` | `<ns>/mavros/global_position/global` (best effort), republished on `/tf`, `<ns>/pose`, `<ns>/fix` | `<ns>/mavros/setpoint_raw/global`, `<ns>/goal`, `<ns>/goal/fix` |
*/
use hetpatrol_grid::{Georeference, LatLon};
use hetpatrol_msgs::geometry_msgs::PoseStamped;
use hetpatrol_msgs::hetpatrol_msgs::{GoalClaim, LockstepTick};
use hetpatrol_msgs::mavros_msgs::GlobalPositionTarget;
use hetpatrol_msgs::rosgraph_msgs::Clock;
use hetpatrol_msgs::sensor_msgs::NavSatFix;
use hetpatrol_msgs::tf2_msgs::TFMessage;
use hetpatrol_msgs::topics;
use hetpatrol_protocol::{AgentId, Bridge, Claim, Goal, Reject, RejectKind, Stamp, VehiclePose};

use crate::{convert as cv, qos, Error, In, Inputs, Out, RosNode};

/// A planner's outputs for its vehicle.
pub struct VehicleOut {
    georef: Georeference,
    goal: Out<PoseStamped>,
    goal_fix: Out<NavSatFix>,
    claims: Out<GoalClaim>,
    tf: Option<Out<TFMessage>>,
    pose: Option<Out<PoseStamped>>,
    fix: Option<Out<NavSatFix>>,
    setpoint: Option<Out<GlobalPositionTarget>>,
}

impl VehicleOut {
    /// The outputs of `agent` reached through `bridge`.
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn new(
        node: &mut RosNode,
        agent: AgentId,
        bridge: Bridge,
        georef: Georeference,
    ) -> Result<VehicleOut, Error> {
        let id = agent.to_string();
        let bridged = bridge != Bridge::Sim;
        let mavros = bridge == Bridge::Mavros;
        Ok(VehicleOut {
            georef,
            goal: node.publisher(&topics::GOAL, Some(&id))?,
            goal_fix: node.publisher(&topics::GOAL_FIX, Some(&id))?,
            claims: node.publisher(&topics::CLAIM, Some(&id))?,
            tf: if bridged {
                Some(node.publisher(&topics::TF, None)?)
            } else {
                None
            },
            pose: if mavros {
                Some(node.publisher(&topics::POSE, Some(&id))?)
            } else {
                None
            },
            fix: if mavros {
                Some(node.publisher(&topics::FIX, Some(&id))?)
            } else {
                None
            },
            setpoint: if mavros {
                Some(node.publisher(&topics::MAVROS_SETPOINT_GLOBAL, Some(&id))?)
            } else {
                None
            },
        })
    }

    /// Publishes a goal in every form the vehicle takes.
    pub fn goal(&self, g: &Goal) {
        self.goal.publish(cv::goal_msg(&self.georef, g));
        self.goal_fix.publish(cv::goal_fix_msg(&self.georef, g));
        if let Some(s) = &self.setpoint {
            s.publish(cv::setpoint_msg(&self.georef, g));
        }
    }

    /// Publishes a claim to the fleet, on the vehicle's own `<ns>/claim`.
    pub fn claim(&self, c: &Claim) {
        self.claims.publish(cv::claim_msg(&self.georef, c));
    }

    /// Publishes a bridged vehicle's pose.
    pub fn pose(&self, p: &VehiclePose) {
        if let Some(tf) = &self.tf {
            tf.publish(cv::tf_msg(std::slice::from_ref(p)));
        }
        if let Some(pose) = &self.pose {
            pose.publish(cv::pose_msg(p));
        }
        if let Some(fix) = &self.fix {
            fix.publish(cv::fix_msg(&self.georef, p));
        }
    }
}

/// The fleet's claims as a node reads them: one `<ns>/claim` subscription per vehicle of the
/// roster but the node's own. Each planner publishes on a topic of its own and never reads it:
/// a node that read the topic it wrote would share it with its own reader (see
/// [`RosNode::subscription_with`]).
pub struct ClaimsIn {
    subs: Vec<(AgentId, In<GoalClaim>)>,
}

impl ClaimsIn {
    /// Subscriptions to the claims of every agent of `agents` but `own`.
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn new(
        node: &mut RosNode,
        agents: impl IntoIterator<Item = AgentId>,
        own: Option<AgentId>,
    ) -> Result<ClaimsIn, Error> {
        let subs = agents
            .into_iter()
            .filter(|a| Some(*a) != own)
            .map(|a| Ok((a, node.subscription(&topics::CLAIM, Some(&a.to_string()))?)))
            .collect::<Result<_, Error>>()?;
        Ok(ClaimsIn { subs })
    }

    /// Adds these inputs to a node's, mapped by `f` with the agent whose topic it came on.
    pub fn add_to<'a, I: 'a>(
        &'a self,
        inputs: &mut Inputs<'a, I>,
        f: impl Fn(AgentId, GoalClaim) -> I + Copy + 'a,
    ) {
        for (a, s) in &self.subs {
            let a = *a;
            inputs.add(s, move |m| f(a, m));
        }
    }

    /// The claim topic of `agent`, for reject counters.
    pub fn topic_of(&self, agent: AgentId) -> &str {
        self.subs
            .iter()
            .find(|(a, _)| *a == agent)
            .map_or(topics::CLAIM.name, |(_, s)| s.topic())
    }

    /// The claim `m`, which came on `agent`'s topic, in core terms.
    ///
    /// # Errors
    /// The message's faults; a claim naming another vehicle than its topic's.
    pub fn convert(
        &self,
        georef: &Georeference,
        agent: AgentId,
        m: &GoalClaim,
    ) -> Result<Claim, Reject> {
        let c = cv::claim_from_msg(georef, m)?;
        if c.agent != agent {
            return Err(Reject::new(
                RejectKind::UnknownAgent,
                format!("a claim of {} on {agent}'s claim topic", c.agent),
            ));
        }
        Ok(c)
    }
}

/// What a bridged vehicle sends its planner node.
pub enum VehicleMsg {
    /// `<ns>/pose`.
    Pose(PoseStamped),
    /// `<ns>/fix` or the MAVROS global position.
    Fix(NavSatFix),
}

/// A planner's inputs from a bridged vehicle (none for a simulated one, whose pose is on
/// `/tf`).
pub struct VehicleIn {
    pose: Option<In<PoseStamped>>,
    fix: Option<In<NavSatFix>>,
}

impl VehicleIn {
    /// The inputs of `agent` reached through `bridge`. The fix subscriptions are best effort,
    /// so that they match any GNSS driver (MAVROS publishes best effort).
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn new(node: &mut RosNode, agent: AgentId, bridge: Bridge) -> Result<VehicleIn, Error> {
        let id = agent.to_string();
        let best_effort = qos::for_class(hetpatrol_msgs::topics::QosClass::SensorBestEffort);
        Ok(match bridge {
            Bridge::Sim => VehicleIn {
                pose: None,
                fix: None,
            },
            Bridge::Ros => VehicleIn {
                pose: Some(node.subscription_with(
                    &topics::POSE,
                    Some(&id),
                    best_effort.clone(),
                )?),
                fix: Some(node.subscription_with(&topics::FIX, Some(&id), best_effort)?),
            },
            Bridge::Mavros => VehicleIn {
                pose: None,
                fix: Some(node.subscription(&topics::MAVROS_GLOBAL_POSITION, Some(&id))?),
            },
        })
    }

    /// Adds these inputs to a node's, mapped by `f`.
    pub fn add_to<'a, I: 'a>(
        &'a self,
        inputs: &mut Inputs<'a, I>,
        f: impl Fn(VehicleMsg) -> I + Copy + 'a,
    ) {
        if let Some(p) = &self.pose {
            inputs.add(p, move |m| f(VehicleMsg::Pose(m)));
        }
        if let Some(x) = &self.fix {
            inputs.add(x, move |m| f(VehicleMsg::Fix(m)));
        }
    }

    /// The topic of the fix input, for reject counters.
    pub fn fix_topic(&self) -> &str {
        self.fix.as_ref().map_or("(fix)", In::topic)
    }

    /// The topic of the pose input, for reject counters.
    pub fn pose_topic(&self) -> &str {
        self.pose.as_ref().map_or("(pose)", In::topic)
    }

    /// The topic `m` came on, for reject counters.
    pub fn topic_of(&self, m: &VehicleMsg) -> &str {
        match m {
            VehicleMsg::Pose(_) => self.pose_topic(),
            VehicleMsg::Fix(_) => self.fix_topic(),
        }
    }

    /// What `m` of `agent` says, in core terms.
    ///
    /// # Errors
    /// The message's faults, with the topic it came on.
    pub fn convert(
        &self,
        georef: &Georeference,
        agent: AgentId,
        m: &VehicleMsg,
    ) -> Result<VehicleUpdate, (&str, Reject)> {
        match m {
            VehicleMsg::Pose(p) => cv::pose_from_msg(georef, agent, p)
                .map(VehicleUpdate::Pose)
                .map_err(|r| (self.pose_topic(), r)),
            VehicleMsg::Fix(f) => cv::latlon_from_fix(f)
                .map(|(stamp, at)| VehicleUpdate::Fix { stamp, at })
                .map_err(|r| (self.fix_topic(), r)),
        }
    }
}

/// A bridged vehicle's message, converted.
#[derive(Clone, Copy, Debug)]
pub enum VehicleUpdate {
    /// Its pose, to take in and to republish on `/tf` ([`VehicleOut::pose`]).
    Pose(VehiclePose),
    /// Its fix, which the planner's helm turns into a pose.
    Fix {
        /// When.
        stamp: Stamp,
        /// Where.
        at: LatLon,
    },
}

/// What gives a node the fleet's time: the world's ticks in lockstep, `/clock` with sim time;
/// neither with wall time, where the node's own clock is the fleet's.
pub struct FleetTime {
    tick: Option<In<LockstepTick>>,
    clock: Option<In<Clock>>,
}

/// A message of the fleet's time.
pub enum TimeMsg {
    /// `/lockstep/tick`.
    Tick(LockstepTick),
    /// `/clock`.
    Clock(Clock),
}

impl TimeMsg {
    /// The time it says.
    ///
    /// # Errors
    /// A malformed tick.
    pub fn stamp(&self) -> Result<Stamp, Reject> {
        match self {
            TimeMsg::Tick(t) => cv::watermarks_from_msg(t).map(|w| w.stamp),
            TimeMsg::Clock(c) => Ok(cv::stamp_of(c.clock)),
        }
    }
}

impl FleetTime {
    /// The subscriptions for a node running `lockstep` or with `sim_time`.
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn subscribe(
        node: &mut RosNode,
        lockstep: bool,
        sim_time: bool,
    ) -> Result<FleetTime, Error> {
        Ok(FleetTime {
            tick: lockstep
                .then(|| node.subscription(&topics::LOCKSTEP_TICK, None))
                .transpose()?,
            clock: (sim_time && !lockstep)
                .then(|| node.subscription(&topics::CLOCK, None))
                .transpose()?,
        })
    }

    /// Whether the node's own (wall) clock is the fleet's time.
    pub fn is_wall(&self) -> bool {
        self.tick.is_none() && self.clock.is_none()
    }

    /// Adds these inputs to a node's, mapped by `f`.
    pub fn add_to<'a, I: 'a>(
        &'a self,
        inputs: &mut Inputs<'a, I>,
        f: impl Fn(TimeMsg) -> I + Copy + 'a,
    ) {
        if let Some(t) = &self.tick {
            inputs.add(t, move |m| f(TimeMsg::Tick(m)));
        }
        if let Some(c) = &self.clock {
            inputs.add(c, move |m| f(TimeMsg::Clock(m)));
        }
    }
}
