/*!
A node: its setup from the command line, and the DDS entities it creates from the typed
topics of `hetpatrol_msgs::topics`.
*/
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use hetpatrol_msgs::topics::{Scope, Topic};
use hetpatrol_msgs::RosType;
use hetpatrol_params::ParamsFile;
use hetpatrol_protocol::Origin;
use ros2_client::{
    Context, MessageInfo, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile, Subscription,
};
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::{
    normalise_namespace, qos, resolve, Counter, Discovery, Error, Rejects, RosArgs, Shutdown,
    Traffic,
};

/// Everything a node shell needs before it creates DDS entities.
#[derive(Clone, Debug)]
pub struct NodeSetup {
    /// Domain and discovery range.
    pub discovery: Discovery,
    /// The fleet's params (file plus this node's `-p` overrides).
    pub params: ParamsFile,
    /// Absolute namespace, `/` for the root.
    pub namespace: String,
    /// Node name.
    pub name: String,
    /// Topic remaps.
    pub remaps: Vec<(String, String)>,
    /// Stop flag.
    pub shutdown: Shutdown,
    /// Shared reject counters.
    pub rejects: Rejects,
    /// Told once the node's participant exists (a launcher orders participant creation with
    /// it; see [`NodeSetup::node`]).
    pub ready: Option<std::sync::mpsc::Sender<()>>,
    /// Fault injection, for tests and drills: each live subscription to one of these topics
    /// (full names) passes on its first `n` messages and drops every later one, as a reliable
    /// reader that RustDDS left stalled does (README, "Limits"). Subscriptions to a
    /// publisher's history ([`RosNode::history`]) are left alone. Empty by default.
    pub stalls: BTreeMap<String, u64>,
}

impl NodeSetup {
    /// A setup for an in-process node: given params, no remaps.
    pub fn new(
        discovery: Discovery,
        params: ParamsFile,
        namespace: &str,
        name: &str,
        shutdown: Shutdown,
    ) -> Result<NodeSetup, Error> {
        Ok(NodeSetup {
            discovery,
            params,
            namespace: normalise_namespace(namespace)?,
            name: name.to_owned(),
            remaps: Vec::new(),
            shutdown,
            rejects: Rejects::default(),
            ready: None,
            stalls: BTreeMap::new(),
        })
    }

    /// A setup from `--ros-args` (and the environment): the params file or the shipped
    /// defaults, `-p` overrides for this node, name and namespace remaps, Ctrl-C handling.
    ///
    /// # Errors
    /// Bad arguments, an unreadable params file, a bad environment.
    pub fn from_ros_args(
        ros: &RosArgs,
        default_name: &str,
        default_namespace: &str,
    ) -> Result<NodeSetup, Error> {
        let mut files = ros.params_files.iter();
        let mut params =
            ParamsFile::load_or_shipped(files.next().map(std::path::PathBuf::as_path))?;
        for f in files {
            params.merge(ParamsFile::load(f)?);
        }
        let names = ros.names_for(default_name);
        let name = names
            .node_name
            .clone()
            .unwrap_or_else(|| default_name.to_owned());
        for p in &ros.params {
            params.set_override(&name, p)?;
        }
        let namespace = match &names.namespace {
            Some(ns) => ns.clone(),
            None => normalise_namespace(default_namespace)?,
        };
        Ok(NodeSetup {
            discovery: Discovery::from_env()?,
            params,
            namespace,
            name,
            remaps: names.remaps,
            shutdown: Shutdown::on_ctrl_c(),
            rejects: Rejects::default(),
            ready: None,
            stalls: BTreeMap::new(),
        })
    }

    /// The node's typed parameters from its own section(s).
    ///
    /// # Errors
    /// Unknown names or values out of range, naming the parameter.
    pub fn node_params<T>(&self, section: &str) -> Result<T, Error>
    where
        T: Serialize + DeserializeOwned + Default + hetpatrol_params::Validate,
    {
        Ok(self.params.node(section, &self.namespace)?)
    }

    /// The parameter table of this node's own `params` (as [`NodeSetup::node_params`] made
    /// them), with `use_sim_time` and `lockstep`; the names in `live` the node applies while
    /// running ([`crate::services`]).
    pub fn parameter_table<T>(&self, params: &T, live: &[&str]) -> crate::ParameterTable
    where
        T: Serialize + DeserializeOwned + Default + hetpatrol_params::Validate,
    {
        crate::ParameterTable::new(
            params,
            &[
                ("use_sim_time", self.use_sim_time()),
                ("lockstep", self.lockstep()),
            ],
            live,
        )
    }

    /// Whether `use_sim_time` is set for this node.
    pub fn use_sim_time(&self) -> bool {
        self.params.use_sim_time(&self.name, &self.namespace)
    }

    /// Whether the deterministic mode (`lockstep`, with sim time) is on for this node.
    pub fn lockstep(&self) -> bool {
        self.params.lockstep(&self.name, &self.namespace)
    }

    /// The last namespace token (`asv_0` for `/asv_0`), empty at the root.
    pub fn namespace_token(&self) -> &str {
        self.namespace.rsplit('/').next().unwrap_or_default()
    }

    /// Creates the node: a participant of its own, then the ROS node in it; then tells
    /// [`NodeSetup::ready`].
    ///
    /// RustDDS announces itself by unicast to the first 12 participant slots of the domain on
    /// `127.0.0.1` only (when loopback has no multicast); participants in later slots meet
    /// through the [`rendezvous`](crate::rendezvous) within about a second. A launcher still
    /// creates the hubs (world, estimator, coordinator) first, waiting for `ready`, so that
    /// they take the low slots that every participant announces itself to at once.
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn node(&self) -> Result<RosNode, Error> {
        let context = self.discovery.context()?;
        if let Some(r) = &self.ready {
            let _ = r.send(());
        }
        let node_name = NodeName::new(&self.namespace, &self.name)
            .map_err(|e| Error::Args(format!("node name: {e:?}")))?;
        let node = context
            .new_node(node_name.clone(), NodeOptions::new().enable_rosout(true))
            .map_err(|e| Error::dds("creating the node", e))?;
        let rosout = crate::rosout::register(
            node.logging_handle(),
            crate::rosout::logger_name(&self.namespace, &self.name),
        );
        Ok(RosNode {
            _held: crate::health::Held::new(),
            _rosout: rosout,
            node,
            context,
            namespace: self.namespace.clone(),
            name: self.name.clone(),
            remaps: self.remaps.clone(),
            rejects: self.rejects.child(),
            traffic: Traffic::default(),
            lockstep: self.lockstep(),
            sim_time: self.use_sim_time(),
            published: BTreeSet::new(),
            read_reliably: BTreeSet::new(),
            node_name,
            stalls: self.stalls.clone(),
        })
    }
}

/// The ros2-client `Name` of an absolute topic name: `/a/b/c` is namespace `/a/b`, base `c`.
///
/// # Errors
/// [`Error::Args`] for a name ros2-client refuses.
pub fn ros_name(full: &str) -> Result<Name, Error> {
    let (ns, base) = match full.rsplit_once('/') {
        Some(("", base)) => ("/", base),
        Some((ns, base)) => (ns, base),
        None => ("/", full),
    };
    Name::new(ns, base).map_err(|e| Error::Args(format!("topic name {full:?}: {e:?}")))
}

/// A live node. Fields drop in order: its count in [`crate::health`], the `/rosout`
/// registration, then the node before its context (participant).
pub struct RosNode {
    _held: crate::health::Held,
    _rosout: crate::rosout::Registration,
    node: Node,
    #[allow(dead_code)]
    context: Context,
    namespace: String,
    name: String,
    remaps: Vec<(String, String)>,
    rejects: Rejects,
    traffic: Traffic,
    lockstep: bool,
    sim_time: bool,
    /// Topics this node publishes, and those it reads reliably (full names).
    published: BTreeSet<String>,
    read_reliably: BTreeSet<String>,
    node_name: NodeName,
    stalls: BTreeMap<String, u64>,
}

impl RosNode {
    /// The node name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The namespace.
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The reject counters.
    pub fn rejects(&self) -> &Rejects {
        &self.rejects
    }

    /// The message counters.
    pub fn traffic(&self) -> &Traffic {
        &self.traffic
    }

    /// Whether the node runs in lockstep.
    pub fn lockstep(&self) -> bool {
        self.lockstep
    }

    /// The `/parameter_events` topic of the node's context.
    pub(crate) fn parameter_events_topic(&self) -> rustdds::Topic {
        self.context.get_parameter_events_topic()
    }

    /// The node's time mode, as its diagnostics name it.
    pub fn lockstep_mode(&self) -> &'static str {
        match (self.lockstep, self.sim_time) {
            (true, _) => "lockstep",
            (false, true) => "free running on sim time",
            (false, false) => "free running on wall time",
        }
    }

    /// The fully qualified name `topic` resolves to in this node (namespace, remaps).
    pub fn resolve(&self, topic: &str) -> String {
        resolve(topic, &self.namespace, &self.name, &self.remaps)
    }

    /// The DDS topic `full` for this node, with a bound on what its writers retain where the
    /// topic or its class has one ([`qos::retained`]); ros2-client's own `create_topic` would
    /// leave RustDDS's 8,192-sample backstop.
    fn topic<T: RosType>(
        &mut self,
        full: &str,
        qos: &QosProfile,
        of: &Topic<T>,
    ) -> Result<rustdds::Topic, Error> {
        let dds_name = ros_name(full)?.to_dds_name("rt", &self.node_name, "");
        let mut policies = rustdds::QosPolicies::from(qos);
        if let Some(limits) = qos::retained(of.qos, of.retained) {
            policies = policies.modify_by(
                &rustdds::QosPolicyBuilder::new()
                    .resource_limits(limits)
                    .build(),
            );
        }
        self.context
            .domain_participant()
            .create_topic(
                dds_name,
                MessageTypeName::new(T::PACKAGE, T::NAME).dds_msg_type(),
                &policies,
                rustdds::TopicKind::NoKey,
            )
            .map_err(|e| Error::dds(&format!("creating topic {full}"), e))
    }

    /// The name `topic` has for this node: a global topic's own (remapped), a vehicle topic
    /// in the namespace of `agent`, or in the node's own namespace when `agent` is `None`.
    ///
    /// # Errors
    /// [`Error::Args`] for an agent id that cannot be a namespace.
    pub fn topic_name<T>(&self, topic: &Topic<T>, agent: Option<&str>) -> Result<String, Error> {
        let name = match (topic.scope, agent) {
            (Scope::Global, _) | (_, None) => topic.name.to_owned(),
            (_, Some(a)) => topic
                .for_agent(a)
                .map_err(|e| Error::Args(format!("topic {}: {e}", topic.name)))?,
        };
        Ok(self.resolve(&name))
    }

    /// A publisher on `topic` (for vehicle topics, in `agent`'s namespace, or the node's own
    /// when `None`) with the topic's QoS.
    ///
    /// A node that also reads the topic must publish before it subscribes (see
    /// [`RosNode::subscription_with`]).
    ///
    /// # Errors
    /// [`Error::Dds`]; [`Error::Setup`] when the node already reads the topic reliably.
    pub fn publisher<T: RosType + Serialize>(
        &mut self,
        topic: &Topic<T>,
        agent: Option<&str>,
    ) -> Result<Out<T>, Error> {
        let full = self.topic_name(topic, agent)?;
        if self.read_reliably.contains(&full) {
            return Err(Error::Setup(format!(
                "{}: publishes {full} after reading it reliably; its own reader could hold \
                 back its writer (publish first)",
                self.name
            )));
        }
        self.published.insert(full.clone());
        let qos = qos::for_class(topic.qos);
        let t = self.topic(&full, &qos, topic)?;
        let publisher = self
            .node
            .create_publisher(&t, Some(qos))
            .map_err(|e| Error::dds(&format!("publisher on {full}"), e))?;
        Ok(Out {
            publisher,
            sent: self.traffic.counter(true, &full),
            topic: full,
            node: self.name.clone(),
            rejects: self.rejects.clone(),
        })
    }

    /// A subscription to `topic` (see [`RosNode::publisher`] for `agent`), with the QoS a
    /// subscriber of its class uses in this node's mode ([`qos::subscription`]).
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn subscription<T: RosType + DeserializeOwned + 'static>(
        &mut self,
        topic: &Topic<T>,
        agent: Option<&str>,
    ) -> Result<In<T>, Error> {
        let qos = qos::subscription(topic.qos, self.lockstep);
        let mut sub = self.subscription_with(topic, agent, qos)?;
        sub.stall_after = self.stalls.get(&sub.topic).copied();
        Ok(sub)
    }

    /// [`RosNode::subscription`] with an explicit QoS (to match a known publisher).
    ///
    /// On a topic the node itself publishes, the reader is best effort. RustDDS 0.15.1 matches
    /// a writer with the readers of its own participant, and now and then such a reader never
    /// acknowledges: the writer then holds every sample as unacknowledged and, after 8,192,
    /// refuses to write (measured: about one start in two). A best-effort reader is left out of
    /// the writer's acknowledgements. The node never hears its own samples anyway, so only the
    /// other publishers' samples lose their repair, which suits the topics where this happens
    /// (`/tf` of external vehicles, `/diagnostics`): each sample replaces the last.
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn subscription_with<T: RosType + DeserializeOwned + 'static>(
        &mut self,
        topic: &Topic<T>,
        agent: Option<&str>,
        mut qos: QosProfile,
    ) -> Result<In<T>, Error> {
        let full = self.topic_name(topic, agent)?;
        if self.published.contains(&full) {
            qos = qos.reliability_best_effort();
        } else if matches!(
            qos.reliability,
            ros2_client::qos::Reliability::Reliable { .. }
        ) {
            self.read_reliably.insert(full.clone());
        }
        let t = self.topic(&full, &qos, topic)?;
        let subscription = self
            .node
            .create_subscription(&t, Some(qos))
            .map_err(|e| Error::dds(&format!("subscription to {full}"), e))?;
        Ok(In {
            subscription,
            traffic: self.traffic.counter(false, &full),
            topic: full,
            stall_after: None,
        })
    }

    /// A subscription to the history of a sensor `topic`: reliable and transient local
    /// whatever the mode, so it receives what each of our own publishers (the world, a bridge)
    /// still holds, but never matches a volatile one. A free-running node that starts late or
    /// restarts [`In::drain`]s it once to recover the data published before it, then drops it.
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn history<T: RosType + DeserializeOwned + 'static>(
        &mut self,
        topic: &Topic<T>,
        agent: Option<&str>,
    ) -> Result<In<T>, Error> {
        let qos = qos::subscription(topic.qos, true);
        self.subscription_with(topic, agent, qos)
    }

    /// A [`RosNode::history`] subscription to `topic` (of `agent`), if discovery knows a
    /// transient-local publisher of it ([`RosNode::histories_known`]); `None` otherwise, as
    /// for a real vehicle's volatile publisher, which keeps nothing to read.
    ///
    /// # Errors
    /// [`Error::Args`] for a bad name, [`Error::Dds`].
    pub fn history_if_kept<T: RosType + DeserializeOwned + 'static>(
        &mut self,
        topic: &Topic<T>,
        agent: Option<&str>,
    ) -> Result<Option<In<T>>, Error> {
        let name = self.topic_name(topic, agent)?;
        if self.histories_known(std::slice::from_ref(&name))?[0] {
            self.history(topic, agent).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Recovers the history of sensor `topic` of every vehicle of `agents` ([`RosNode::history`]):
    /// subscribes to all of them, waits at least `settle` and until discovery knows a durable
    /// publisher of each (at most [`HISTORY_DISCOVERY_LIMIT`]), then hands each message (or
    /// its decoding error) to `f` in the order each publisher sent them. Returns how many
    /// messages came.
    ///
    /// A fixed wait was too short on a loaded machine: a restarted estimator that took its
    /// history before discovery had matched the world's writers started from an empty lake.
    /// Waiting for the writers costs a fresh start nothing but their discovery, which the node
    /// needs anyway; a publisher known to discovery then gets [`HISTORY_FIRST_LIMIT`] to send
    /// its first message (an empty history sends none).
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn recover_history<T: RosType + DeserializeOwned + 'static>(
        &mut self,
        topic: &Topic<T>,
        agents: &[hetpatrol_protocol::AgentId],
        settle: Duration,
        mut f: impl FnMut(hetpatrol_protocol::AgentId, Arrived<T>),
    ) -> Result<usize, Error> {
        let subs = agents
            .iter()
            .map(|a| Ok((*a, self.history(topic, Some(&a.to_string()))?)))
            .collect::<Result<Vec<_>, Error>>()?;
        let names = subs
            .iter()
            .map(|(_, s)| s.topic().to_owned())
            .collect::<Vec<String>>();
        let t0 = Instant::now();
        let mut known = vec![false; subs.len()];
        loop {
            for (k, now) in known.iter_mut().zip(self.histories_known(&names)?) {
                *k = *k || now;
            }
            let waited = t0.elapsed();
            if (waited >= settle && known.iter().all(|k| *k)) || waited >= HISTORY_DISCOVERY_LIMIT {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // Every subscription at once: a publisher known to discovery may still need a few
        // heartbeats to learn of this reader and send what it holds.
        let mut got: Vec<Vec<Arrived<T>>> = subs.iter().map(|_| Vec::new()).collect();
        let mut last: Vec<Option<Instant>> = vec![None; subs.len()];
        let started = Instant::now();
        loop {
            let mut busy = false;
            for (i, (_, sub)) in subs.iter().enumerate() {
                if sub.take_arrived(&mut got[i]) {
                    last[i] = Some(Instant::now());
                }
                let waiting = match last[i] {
                    Some(t) => t.elapsed() < HISTORY_QUIET,
                    None => known[i] && started.elapsed() < HISTORY_FIRST_LIMIT,
                };
                busy |= waiting;
            }
            if !busy || started.elapsed() >= HISTORY_DRAIN_LIMIT {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let mut n = 0;
        for ((a, _), msgs) in subs.iter().zip(got) {
            for m in msgs {
                n += 1;
                f(*a, m);
            }
        }
        Ok(n)
    }

    /// For each resolved topic name of `topics`, whether discovery knows a transient-local
    /// publisher of it, whose history a [`RosNode::history`] subscription would receive.
    ///
    /// # Errors
    /// [`Error::Args`] for a name that is not a valid ROS name.
    pub fn histories_known(&self, topics: &[String]) -> Result<Vec<bool>, Error> {
        let names = topics
            .iter()
            .map(|t| Ok(ros_name(t)?.to_dds_name("rt", &self.node_name, "")))
            .collect::<Result<Vec<String>, Error>>()?;
        let writers = self.context.domain_participant().discovered_writers();
        Ok(names
            .iter()
            .map(|name| {
                writers.iter().any(|w| {
                    w.publication_topic_data.topic_name == *name
                        && matches!(
                            w.publication_topic_data.durability,
                            Some(rustdds::policy::Durability::TransientLocal)
                        )
                })
            })
            .collect())
    }

    /// The underlying ros2-client node.
    pub fn inner(&mut self) -> &mut Node {
        &mut self.node
    }
}

/// The longest [`RosNode::recover_history`] waits for discovery to know the publishers.
pub const HISTORY_DISCOVERY_LIMIT: Duration = Duration::from_secs(4);
/// How long a known publisher gets to send the first message of its history.
pub const HISTORY_FIRST_LIMIT: Duration = Duration::from_millis(800);
/// A history is complete once its topic has been quiet this long.
pub const HISTORY_QUIET: Duration = Duration::from_millis(150);
/// The longest the messages of a history are taken for.
pub const HISTORY_DRAIN_LIMIT: Duration = Duration::from_secs(5);

/// A publisher that knows its topic's name. A refused publish (a full send window for longer
/// than [`qos::SEND_WAIT`], a participant going away) is logged and counted as
/// `publish_failed` on the topic, never fatal: one slow subscriber must not stop a node.
pub struct Out<T: Serialize> {
    publisher: Publisher<T>,
    topic: String,
    node: String,
    rejects: Rejects,
    sent: Counter,
}

impl<T: Serialize + std::fmt::Debug> Out<T> {
    /// Publishes `msg`; whether it went out.
    pub fn publish(&self, msg: T) -> bool {
        match self.publisher.publish(msg) {
            Ok(()) => {
                self.sent.bump();
                true
            }
            Err(e) => {
                self.rejects
                    .reject(&self.node, &self.topic, "publish_failed", &e);
                false
            }
        }
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// A message taken from a subscription, with where it came from, or why it did not decode.
pub type Arrived<T> = Result<(T, Origin), String>;

/// Where a received message came from: its publisher and the publisher's own count of it.
pub fn origin(info: &MessageInfo) -> Origin {
    Origin {
        publisher: info.publisher_gid().to_bytes16(),
        number: info.sequence_number(),
    }
}

/// A subscription that knows its topic's name.
pub struct In<T> {
    subscription: Subscription<T>,
    topic: String,
    traffic: Counter,
    /// Injected fault: messages after this many are dropped ([`NodeSetup::stalls`]).
    stall_after: Option<u64>,
}

impl<T: DeserializeOwned + 'static> In<T> {
    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The ros2-client subscription.
    pub fn inner(&self) -> &Subscription<T> {
        &self.subscription
    }

    /// The counter of the messages taken in on this topic.
    pub fn counter(&self) -> &Counter {
        &self.traffic
    }

    /// After how many messages an injected fault stalls this subscription
    /// ([`NodeSetup::stalls`]), if one does.
    pub fn stall_after(&self) -> Option<u64> {
        self.stall_after
    }

    /// Takes everything that arrives until the topic has been quiet for `quiet`, or `limit`
    /// has passed. Messages that do not decode are returned as errors, for the caller to
    /// count.
    pub fn drain(&self, quiet: Duration, limit: Duration) -> Vec<Arrived<T>> {
        let t0 = Instant::now();
        let mut last = t0;
        let mut got = Vec::new();
        while t0.elapsed() < limit {
            if self.take_arrived(&mut got) {
                last = Instant::now();
            }
            if last.elapsed() >= quiet {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        got
    }

    /// Takes what has arrived, without waiting, into `got`, up to the first message that does
    /// not decode (returned as an error, for the caller to count); whether anything came.
    pub fn take_arrived(&self, got: &mut Vec<Arrived<T>>) -> bool {
        let before = got.len();
        loop {
            match self.subscription.take() {
                Ok(Some((m, info))) => got.push(Ok((m, origin(&info)))),
                Ok(None) => break,
                Err(e) => {
                    got.push(Err(e.to_string()));
                    break;
                }
            }
        }
        got.len() > before
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn splits_topic_names() {
        assert!(ros_name("/importance_estimate/grid").is_ok());
        assert!(ros_name("/clock").is_ok());
        assert!(ros_name("/a b").is_err());
    }

    #[test]
    fn setup_reads_node_params_and_overrides() {
        let (_, ros) = RosArgs::parse([
            "--ros-args",
            "-p",
            "lookahead:=6",
            "-r",
            "__ns:=/asv_2",
            "-r",
            "__node:=asv",
        ])
        .unwrap();
        let s = NodeSetup::from_ros_args(&ros, "asv", "/").unwrap();
        assert_eq!(s.namespace, "/asv_2");
        assert_eq!(s.namespace_token(), "asv_2");
        assert!(
            s.use_sim_time(),
            "the shipped /** section sets use_sim_time"
        );
        #[derive(serde::Serialize, serde::Deserialize, Default)]
        #[serde(default)]
        struct P {
            lookahead: u32,
        }
        impl hetpatrol_params::Validate for P {
            fn validate(&self) -> Result<(), hetpatrol_params::Invalid> {
                Ok(())
            }
        }
        let p: P = s.node_params("asv").unwrap();
        assert_eq!(p.lookahead, 6);
    }
}
