/*!
DDS QoS profiles of the [`QosClass`]es in `hetpatrol_msgs::topics`, which owns the table of
which topic uses which.

A publisher always uses its topic's class. A subscription usually does too, with the
exceptions of sensor data, `/tf` and the claims. In lockstep the world waits for every
sample, pose and claim of a state, so one published in the instant before two endpoints match
must not be lost: those subscriptions then ask for the publisher's history (reliable,
transient local). Free running, a subscriber must also match a real vehicle's volatile
publisher (a tf2 broadcaster is reliable and volatile), which a transient-local subscription
never does (a stricter subscriber than publisher never matches, REP-2003); poses and claims
are sent again every period anyway: those subscriptions are then reliable and volatile.

Free running, a transient-local subscription across a radio link also failed, now and then,
to come back after a 30 s partition when both hosts were loaded (RustDDS 0.15.1): the
coordinator's `/tf` never did in the 20 s after the heal in 2 runs of 2, and with `/tf` read
volatile, one ASV's claims did not in 1 run of 2, while the samples, read volatile, resumed
at once in every run. Read volatile, they all resume within a second of the heal
(`tests/partition.rs`). The latched map-class topics stay transient local: a node that starts
late must still get the map and the latest maps. A guided planner reads a map stream gone
silent again from its publisher's history ([`crate::LatestReadings`]).
*/
use std::time::Duration;

use hetpatrol_msgs::topics::{Durability, QosClass, Reliability};
use ros2_client::qos::{Durability as DdsDurability, History, WhenFull};
use ros2_client::QosProfile;

/// How long a reliable `publish` waits for room in a full send window.
pub const SEND_WAIT: Duration = Duration::from_secs(2);

/// Reader history of [`QosClass::Command`] subscriptions.
pub const COMMAND_READER_DEPTH: usize = 256;

/// The profile of a class, as a publisher uses it.
pub fn for_class(class: QosClass) -> QosProfile {
    let base = match class.reliability() {
        Reliability::Reliable => {
            QosProfile::publisher_default().reliability_reliable(WhenFull::Wait(SEND_WAIT))
        }
        Reliability::BestEffort => QosProfile::subscription_default().reliability_best_effort(),
    };
    base.durability(match class.durability() {
        Durability::Volatile => DdsDurability::Volatile,
        Durability::TransientLocal => DdsDurability::TransientLocal,
    })
    .history(History::KeepLast {
        depth: class.depth(),
    })
}

/// Samples a writer of the map class retains at most, and may have unacknowledged.
pub const MAP_RETAINED: usize = 256;

/// The resource limits of a topic of `class` whose own bound is `topic` (`Topic::retained`),
/// where it has any: the topic's own, else [`MAP_RETAINED`] samples for the map class, else
/// RustDDS's default (8,192).
///
/// RustDDS 0.15.1 keeps every sample of a reliable, transient-local writer that no reader has
/// acknowledged, up to its 8,192-sample backstop, and a writer without any reader counts as
/// acknowledged by none: the view-only latched topics (grids, the ASV idleness image with no
/// guided planner, paths, markers) grew by hundreds of MiB a minute at `--rtf 0`. With a
/// resource limit the backstop is this instead. It also bounds how many samples may be
/// unacknowledged before a write waits (for [`SEND_WAIT`]), so only the map class, whose
/// latched maps and grids are large and come at most once per state, gets one: `/tf`, the
/// sensor data and the claims keep their deep window through a partition.
pub fn retained(class: QosClass, topic: Option<usize>) -> Option<rustdds::policy::ResourceLimits> {
    let n = topic.or((class == QosClass::Map).then_some(MAP_RETAINED))?;
    let n = i32::try_from(n).unwrap_or(i32::MAX);
    Some(rustdds::policy::ResourceLimits {
        max_samples: n,
        max_instances: 1,
        max_samples_per_instance: n,
    })
}

/// The profile of service requests and replies, as `rmw_qos_profile_services_default`:
/// reliable, volatile, keep last 10.
pub fn services() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(SEND_WAIT))
        .durability(DdsDurability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// The profile a subscription to a topic of `class` uses (see the module docs).
pub fn subscription(class: QosClass, lockstep: bool) -> QosProfile {
    match class {
        QosClass::Sensor | QosClass::Tf if !lockstep => {
            for_class(class).durability(DdsDurability::Volatile)
        }
        // Reader history is not part of QoS matching; a deep one keeps one writer's claim
        // from replacing another's before the node takes it. Free running, every claim is
        // sent again each heartbeat, so nothing needs the writer's history.
        QosClass::Command => {
            let p = for_class(class).history(History::KeepLast {
                depth: COMMAND_READER_DEPTH,
            });
            if lockstep {
                p
            } else {
                p.durability(DdsDurability::Volatile)
            }
        }
        _ => for_class(class),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability as DdsReliability;

    #[test]
    fn only_the_map_class_bounds_what_its_writers_retain() {
        for class in QosClass::ALL {
            let limits = retained(class, None);
            if class == QosClass::Map {
                let l = limits.unwrap();
                assert_eq!((l.max_samples, l.max_samples_per_instance), (256, 256));
            } else {
                assert!(limits.is_none(), "{class:?}");
            }
        }
    }

    #[test]
    fn a_topic_of_its_own_bound_keeps_that_many_whatever_its_class() {
        use hetpatrol_msgs::topics;
        for topic in [topics::PATH.spec(), topics::MARKERS.spec()] {
            assert_eq!(topic.qos, QosClass::Map, "{}", topic.name);
        }
        let view = retained(topics::PATH.qos, topics::PATH.retained).unwrap();
        assert_eq!((view.max_samples, view.max_samples_per_instance), (8, 8));
        let event = retained(QosClass::Event, Some(3)).unwrap();
        assert_eq!(event.max_samples, 3);
        assert_eq!(
            topics::MAP.retained,
            None,
            "the map's writers keep the class's bound"
        );
    }

    #[test]
    fn profiles_follow_the_table() {
        let clock = for_class(QosClass::Clock);
        assert_eq!(clock.reliability, DdsReliability::BestEffort);
        assert_eq!(clock.history, History::KeepLast { depth: 1 });
        for c in [QosClass::Map, QosClass::Command, QosClass::Tf] {
            let p = for_class(c);
            assert!(matches!(p.reliability, DdsReliability::Reliable { .. }));
            assert_eq!(p.durability, DdsDurability::TransientLocal);
        }
        assert_eq!(
            for_class(QosClass::Map).history,
            History::KeepLast { depth: 1 }
        );
        assert_eq!(
            for_class(QosClass::Command).history,
            History::KeepLast { depth: 1 }
        );
        assert_eq!(
            for_class(QosClass::Tf).history,
            History::KeepLast { depth: 100 }
        );
        assert_eq!(
            subscription(QosClass::Command, true).history,
            History::KeepLast {
                depth: COMMAND_READER_DEPTH
            }
        );
        assert_eq!(
            subscription(QosClass::Command, true).durability,
            DdsDurability::TransientLocal
        );
        let free = subscription(QosClass::Command, false);
        assert_eq!(free.durability, DdsDurability::Volatile);
        assert_eq!(
            free.history,
            History::KeepLast {
                depth: COMMAND_READER_DEPTH
            }
        );
        let sensor = for_class(QosClass::Sensor);
        assert_eq!(sensor.history, History::KeepLast { depth: 1000 });
        assert_eq!(sensor.durability, DdsDurability::TransientLocal);
        assert_eq!(
            for_class(QosClass::SensorBestEffort).reliability,
            DdsReliability::BestEffort
        );
        assert_eq!(
            for_class(QosClass::Event).durability,
            DdsDurability::Volatile
        );
        assert_eq!(
            subscription(QosClass::Sensor, false).durability,
            DdsDurability::Volatile,
            "free running, a real vehicle's volatile publisher must match"
        );
        assert_eq!(subscription(QosClass::Sensor, true), sensor);
        assert_eq!(
            subscription(QosClass::Tf, false).durability,
            DdsDurability::Volatile,
            "free running, a tf2 broadcaster (volatile) must match"
        );
        assert_eq!(subscription(QosClass::Tf, true), for_class(QosClass::Tf));
    }
}
