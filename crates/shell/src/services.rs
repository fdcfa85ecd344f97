/*!
What every node answers and reports besides its own topics: the six `rcl_interfaces`
parameter services over its [`ParameterTable`], and its health on `/diagnostics`.

ros2-client offers both only through its `Spinner`, which also subscribes `/clock` as
`builtin_interfaces/Time` where the topic is `rosgraph_msgs/Clock`: a second type on one topic
that graph tools report as a conflict. So the servers are created here on the node, and the
node loop ([`crate::Inputs::serve`]) answers them between messages, on its own thread, as it
handles everything else: a set request reaches the node's state in order with its messages.

The services are `<node>/list_parameters`, `get_parameters`, `get_parameter_types`,
`describe_parameters`, `set_parameters` and `set_parameters_atomically`, as rclcpp names them,
so `ros2 param`, rqt and rclpy's parameter client work unchanged; an applied set is announced
on `/parameter_events`.
*/
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use hetpatrol_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hetpatrol_msgs::std_msgs::Header;
use hetpatrol_msgs::topics;
use ros2_client::parameters::{raw, ParameterValue};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::service::Server;
use ros2_client::{Name, ServiceMapping, ServiceTypeName};
use serde_yaml::Value;

use crate::parameters::{type_code, ParameterTable, SetOutcome};
use crate::{Error, Out, Rejects, RosNode, Traffic};

/// How often `/diagnostics` goes out.
pub const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);

/// Turns an applied params tree into the node's input; `Err` refuses the set.
type Apply<I> = Box<dyn Fn(Value) -> Result<I, String>>;

/// The `apply` of a node that applies no parameter while running: every set is refused
/// before it gets here, by the table.
pub fn read_only<I>(_: Value) -> Result<I, String> {
    Err("this node applies no parameter while running".to_owned())
}

/// The `apply` of a node whose live parameters come as its typed params struct `T`, made into
/// an input by `f`.
pub fn typed<T: serde::de::DeserializeOwned, I>(
    f: impl Fn(T) -> I + 'static,
) -> impl Fn(Value) -> Result<I, String> + 'static {
    move |tree| {
        serde_yaml::from_value(tree)
            .map(&f)
            .map_err(|e| e.to_string())
    }
}

/// A node's parameter services and diagnostics.
pub struct Services<I> {
    table: ParameterTable,
    apply: Apply<I>,
    list: Server<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    get: Server<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
    set: Server<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomically: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    health: Health,
    diagnostics: Out<DiagnosticArray>,
    events: ros2_client::Publisher<raw::ParameterEvent>,
    fqn: String,
    next_report: Instant,
    node: String,
    rejects: Rejects,
}

impl RosNode {
    /// The parameter services over `table` and the `/diagnostics` publisher of this node.
    /// An accepted set of a live parameter becomes the input `apply` makes of the node's
    /// params tree after the change, handed to the node loop like a message.
    ///
    /// # Errors
    /// [`Error::Dds`].
    pub fn services<I>(
        &mut self,
        table: ParameterTable,
        apply: impl Fn(Value) -> Result<I, String> + 'static,
    ) -> Result<Services<I>, Error> {
        let fqn = if self.namespace() == "/" {
            format!("/{}", self.name())
        } else {
            format!("{}/{}", self.namespace(), self.name())
        };
        let qos = crate::qos::services();
        let node = self.inner();
        macro_rules! server {
            ($base:literal, $ty:literal) => {{
                let name = Name::new(&fqn, $base)
                    .map_err(|e| Error::Args(format!("service {fqn}/{}: {e:?}", $base)))?;
                node.create_server(
                    ServiceMapping::Enhanced,
                    &name,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| Error::dds(&format!("service {fqn}/{}", $base), e))?
            }};
        }
        let list = server!("list_parameters", "ListParameters");
        let get = server!("get_parameters", "GetParameters");
        let types = server!("get_parameter_types", "GetParameterTypes");
        let describe = server!("describe_parameters", "DescribeParameters");
        let set = server!("set_parameters", "SetParameters");
        let set_atomically = server!("set_parameters_atomically", "SetParametersAtomically");
        let diagnostics = self.publisher(&topics::DIAGNOSTICS, None)?;
        let events_topic = self.parameter_events_topic();
        let events = self
            .inner()
            .create_publisher(&events_topic, None)
            .map_err(|e| Error::dds("publisher on /parameter_events", e))?;
        Ok(Services {
            table,
            apply: Box::new(apply),
            list,
            get,
            types,
            describe,
            set,
            set_atomically,
            health: Health::new(&fqn, self.lockstep_mode(), self.traffic().clone()),
            diagnostics,
            events,
            fqn: fqn.clone(),
            next_report: Instant::now() + DIAGNOSTICS_PERIOD,
            node: self.name().to_owned(),
            rejects: self.rejects().clone(),
        })
    }
}

impl<I> Services<I> {
    /// Values the node adds to its diagnostics (its state, what it waits for), kept until
    /// changed.
    pub fn notes(&self) -> Notes {
        self.health.notes.clone()
    }

    /// Answers every pending request; the inputs of applied sets go to `out`. Then reports
    /// on `/diagnostics` when [`DIAGNOSTICS_PERIOD`] has passed.
    pub fn serve(&mut self, out: &mut Vec<I>) {
        self.answer(out);
        if Instant::now() >= self.next_report {
            self.next_report = Instant::now() + DIAGNOSTICS_PERIOD;
            let status = self.health.status(&self.rejects);
            self.diagnostics.publish(DiagnosticArray {
                header: Header {
                    stamp: crate::convert::time_of(crate::wall_stamp()),
                    frame_id: String::new(),
                },
                status: vec![status],
            });
        }
    }

    fn answer(&mut self, out: &mut Vec<I>) {
        while let Some((id, r)) = self.take(|s| s.list.receive_request()) {
            let (names, prefixes) = self.table.list(&r.prefixes, r.depth);
            let resp = rcl::ListParametersResponse {
                result: rcl::ListParametersResult { names, prefixes },
            };
            self.reply(self.list.send_response(id, resp));
        }
        while let Some((id, r)) = self.take(|s| s.get.receive_request()) {
            let values = r
                .names
                .iter()
                .map(|n| {
                    self.table
                        .get(n)
                        .map_or(ParameterValue::NotSet, |e| e.value.clone())
                        .into()
                })
                .collect();
            self.reply(
                self.get
                    .send_response(id, rcl::GetParametersResponse { values }),
            );
        }
        while let Some((id, r)) = self.take(|s| s.types.receive_request()) {
            let values = r
                .names
                .iter()
                .map(|n| self.table.get(n).map_or(0, |e| type_code(&e.value)))
                .collect();
            let resp = rcl::GetParameterTypesResponse { values };
            self.reply(self.types.send_response(id, resp));
        }
        while let Some((id, r)) = self.take(|s| s.describe.receive_request()) {
            let values = r.names.iter().map(|n| self.descriptor(n)).collect();
            let resp = rcl::DescribeParametersResponse { values };
            self.reply(self.describe.send_response(id, resp));
        }
        while let Some((id, r)) = self.take(|s| s.set.receive_request()) {
            let results = r
                .parameter
                .into_iter()
                .map(|p| {
                    let change = [(p.name, ParameterValue::from(p.value))];
                    self.apply_all(&change, out)
                })
                .collect();
            self.reply(
                self.set
                    .send_response(id, rcl::SetParametersResponse { results }),
            );
        }
        while let Some((id, r)) = self.take(|s| s.set_atomically.receive_request()) {
            let changes: Vec<(String, ParameterValue)> = r
                .parameter
                .into_iter()
                .map(|p| (p.name, ParameterValue::from(p.value)))
                .collect();
            let result = self.apply_all(&changes, out);
            let resp = rcl::SetParametersAtomicallyResponse { result };
            self.reply(self.set_atomically.send_response(id, resp));
        }
    }

    /// One request from `receive`, or `None`; a request that does not decode is counted.
    fn take<R>(&self, receive: impl Fn(&Self) -> ros2_client::ReadResult<Option<R>>) -> Option<R> {
        loop {
            match receive(self) {
                Ok(r) => return r,
                Err(e) => {
                    self.rejects
                        .reject(&self.node, "(parameter services)", "undecodable", &e)
                }
            }
        }
    }

    fn reply<E: std::fmt::Debug>(&self, sent: Result<(), E>) {
        if let Err(e) = sent {
            self.rejects.reject(
                &self.node,
                "(parameter services)",
                "reply_failed",
                &format!("{e:?}"),
            );
        }
    }

    fn apply_all(
        &mut self,
        changes: &[(String, ParameterValue)],
        out: &mut Vec<I>,
    ) -> raw::SetParametersResult {
        let outcome = match self.table.try_set_all(changes) {
            SetOutcome::Applied(tree) => match (self.apply)(tree.clone()) {
                Ok(input) => {
                    out.push(input);
                    self.table.commit(tree);
                    self.announce(changes);
                    Ok(())
                }
                Err(why) => Err(why),
            },
            SetOutcome::Refused(why) => Err(why),
        };
        let names: Vec<&str> = changes.iter().map(|(n, _)| n.as_str()).collect();
        match outcome {
            Ok(()) => {
                tracing::info!(node = %self.node, parameters = ?names, "parameters set");
                raw::SetParametersResult {
                    successful: true,
                    reason: String::new(),
                }
            }
            Err(reason) => {
                // A warning, so that it reaches /rosout at the default level too.
                tracing::warn!(node = %self.node, parameters = ?names, "refused a parameter set: {reason}");
                raw::SetParametersResult {
                    successful: false,
                    reason,
                }
            }
        }
    }

    /// Tells `/parameter_events` (rqt, `ros2 param` watchers) what changed, with the values
    /// the table now holds.
    fn announce(&self, changes: &[(String, ParameterValue)]) {
        let changed = changes
            .iter()
            .filter_map(|(name, _)| {
                self.table.get(name).map(|e| raw::Parameter {
                    name: name.clone(),
                    value: e.value.clone().into(),
                })
            })
            .collect();
        let event = raw::ParameterEvent {
            stamp: ros2_client::builtin_interfaces::Time::now(),
            node: self.fqn.clone(),
            new_parameters: Vec::new(),
            changed_parameters: changed,
            deleted_parameters: Vec::new(),
        };
        if let Err(e) = self.events.publish(event) {
            self.rejects
                .reject(&self.node, "/parameter_events", "publish_failed", &e);
        }
    }

    fn descriptor(&self, name: &str) -> raw::ParameterDescriptor {
        let (ty, read_only, constraints) = match self.table.get(name) {
            Some(e) if e.live => (type_code(&e.value), false, "applied while the node runs"),
            Some(e) => (
                type_code(&e.value),
                true,
                "read-only while the node runs: set it in the params file or with -p at start",
            ),
            None => (0, true, "not declared by this node"),
        };
        raw::ParameterDescriptor {
            name: name.to_owned(),
            r#type: ty,
            description: String::new(),
            additional_constraints: constraints.to_owned(),
            read_only,
            dynamic_typing: false,
            floating_point_range: Vec::new(),
            integer_range: Vec::new(),
        }
    }
}

/// Values a node adds to its diagnostics. Cheap to clone (shared).
#[derive(Clone, Debug, Default)]
pub struct Notes(std::sync::Arc<std::sync::Mutex<BTreeMap<String, String>>>);

impl Notes {
    /// Sets `key` to `value`.
    pub fn set(&self, key: &str, value: impl std::fmt::Display) {
        let mut m = match self.0.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        m.insert(key.to_owned(), value.to_string());
    }

    fn all(&self) -> Vec<(String, String)> {
        let m = match self.0.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        m.iter().map(|(k, v)| (k.clone(), v.clone())).collect()
    }
}

/// A node's health between two reports: message rates from the traffic counters, refusals
/// since the last report.
struct Health {
    fqn: String,
    mode: &'static str,
    traffic: Traffic,
    notes: Notes,
    last: Instant,
    last_traffic: BTreeMap<(bool, String), u64>,
    last_refused: u64,
}

impl Health {
    fn new(fqn: &str, mode: &'static str, traffic: Traffic) -> Health {
        Health {
            fqn: fqn.to_owned(),
            mode,
            traffic,
            notes: Notes::default(),
            last: Instant::now(),
            last_traffic: BTreeMap::new(),
            last_refused: 0,
        }
    }

    fn status(&mut self, rejects: &Rejects) -> DiagnosticStatus {
        let dt = self.last.elapsed().as_secs_f64().max(1e-3);
        self.last = Instant::now();
        let now = self.traffic.counts();
        let rejected = rejects.counts();
        let refused: u64 = rejected.iter().map(|r| r.2).sum();
        let fresh = refused.saturating_sub(self.last_refused);
        self.last_refused = refused;
        let (values, rows) = report(self.mode, &now, &self.last_traffic, &rejected, dt);
        self.last_traffic = now;
        let mut values = values;
        values.extend(
            self.notes
                .all()
                .into_iter()
                .map(|(key, value)| KeyValue { key, value }),
        );
        let (level, message) = if fresh > 0 {
            (
                DiagnosticStatus::WARN,
                format!("{fresh} messages refused in the last {dt:.1} s ({refused} in all)"),
            )
        } else {
            (
                DiagnosticStatus::OK,
                format!("{rows} topics, {refused} messages refused in all"),
            )
        };
        DiagnosticStatus {
            level,
            name: format!("{}: intake", self.fqn.trim_start_matches('/')),
            message,
            hardware_id: self.fqn.clone(),
            values,
        }
    }
}

/// The key-values of one report: the mode, each topic's rate and total (`in` for
/// subscriptions, `out` for publishers), each refusal counter; and how many topics there are.
fn report(
    mode: &str,
    now: &BTreeMap<(bool, String), u64>,
    before: &BTreeMap<(bool, String), u64>,
    rejected: &[(String, String, u64)],
    dt: f64,
) -> (Vec<KeyValue>, usize) {
    let kv = |key: String, value: String| KeyValue { key, value };
    let mut values = vec![kv("mode".to_owned(), mode.to_owned())];
    for ((outgoing, topic), n) in now {
        let dir = if *outgoing { "out" } else { "in" };
        let rate = n.saturating_sub(
            before
                .get(&(*outgoing, topic.clone()))
                .copied()
                .unwrap_or(0),
        ) as f64
            / dt;
        values.push(kv(
            format!("{dir} {topic} rate (msg/s)"),
            format!("{rate:.2}"),
        ));
        values.push(kv(format!("{dir} {topic} total"), n.to_string()));
    }
    for (topic, kind, n) in rejected {
        values.push(kv(format!("refused {topic} {kind}"), n.to_string()));
    }
    (values, now.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_report_gives_rates_totals_and_refusals() {
        let now = BTreeMap::from([
            ((false, "/asv_0/water_sample".to_owned()), 30),
            ((true, "/importance_estimate".to_owned()), 4),
        ]);
        let before = BTreeMap::from([((false, "/asv_0/water_sample".to_owned()), 10)]);
        let rejected = vec![("/asv_0/water_sample".to_owned(), "non_finite".to_owned(), 2)];
        let (values, rows) = report("lockstep", &now, &before, &rejected, 2.0);
        let get = |k: &str| {
            values
                .iter()
                .find(|v| v.key == k)
                .unwrap_or_else(|| panic!("{k} missing from {values:?}"))
                .value
                .clone()
        };
        assert_eq!(rows, 2);
        assert_eq!(get("mode"), "lockstep");
        // 20 new samples over 2 s.
        assert_eq!(get("in /asv_0/water_sample rate (msg/s)"), "10.00");
        assert_eq!(get("in /asv_0/water_sample total"), "30");
        assert_eq!(get("out /importance_estimate rate (msg/s)"), "2.00");
        assert_eq!(get("refused /asv_0/water_sample non_finite"), "2");
    }

    #[test]
    fn health_warns_while_refusals_come_in() {
        let traffic = Traffic::default();
        let rejects = Rejects::default();
        let mut h = Health::new("/estimator", "lockstep", traffic.clone());
        traffic.count(false, "/asv_0/water_sample");
        let s = h.status(&rejects);
        assert_eq!(s.level, DiagnosticStatus::OK, "{s:?}");
        assert_eq!(s.name, "estimator: intake");
        assert_eq!(s.hardware_id, "/estimator");
        rejects.reject("estimator", "/asv_0/water_sample", "non_finite", &"NaN");
        let s = h.status(&rejects);
        assert_eq!(s.level, DiagnosticStatus::WARN, "{s:?}");
        assert!(s.message.starts_with("1 messages refused"), "{}", s.message);
        // Nothing new: back to OK, the total still reported.
        let s = h.status(&rejects);
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert!(
            s.message.contains("1 messages refused in all"),
            "{}",
            s.message
        );
        h.notes.set("state", 12);
        let s = h.status(&rejects);
        assert!(s.values.contains(&KeyValue {
            key: "state".into(),
            value: "12".into()
        }));
    }
}
