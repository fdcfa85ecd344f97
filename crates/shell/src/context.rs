/*!
The DDS side of a node: which domain, which networks, and one `Context` per node.

ros2-client's `Context::new()` always joins domain 0 on every interface, and neither it nor
RustDDS reads `ROS_DOMAIN_ID` or `ROS_AUTOMATIC_DISCOVERY_RANGE`. [`Discovery`] reads them the
way rcl does, with one deliberate difference: the default range is **localhost**, so a node
started on a laptop or in CI never sends SPDP multicast out of the machine. A deployment that
wants to reach vehicles on the LAN says so with `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`.
`ROS_LOCALHOST_ONLY` is read only to warn that Kilted ignores it. `ROS_STATIC_PEERS` (hosts
that discovery reaches by unicast, for networks without multicast) needs `SUBNET` here: a
loopback-only participant advertises no address such a peer could reach, and RustDDS sends
multicast on every interface it advertises, so the two cannot be had apart.

Every participant's process also runs the discovery [`rendezvous`](crate::rendezvous), which
lets any number of participants on one machine meet without multicast on `lo`, and carries
the announcements to and from the static peers.

Two ros2-client nodes sharing one `Context` cannot talk to each other on a loopback without
multicast (RustDDS advertises no unicast locator for its own participant there), so every node,
also in one process, gets its own [`Context`] from [`Discovery::context`].
*/
use std::net::Ipv4Addr;

use ros2_client::Context;

use crate::Error;

/// Which interfaces DDS discovery and data may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    /// Loopback only (the default here): nothing leaves the machine.
    Localhost,
    /// Every interface with multicast: the vehicles on the LAN (`SUBNET`).
    Subnet,
}

/// Domain id and discovery range of the participants a process creates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Discovery {
    /// DDS domain (0..=232).
    pub domain_id: u16,
    /// Discovery range.
    pub range: Range,
}

impl Default for Discovery {
    fn default() -> Self {
        Discovery {
            domain_id: 0,
            range: Range::Localhost,
        }
    }
}

/// The largest domain id whose well-known ports still fit in 16 bits.
pub const MAX_DOMAIN_ID: u16 = 232;

impl Discovery {
    /// Loopback-only discovery on `domain_id` (what tests use, one domain per test).
    pub fn localhost(domain_id: u16) -> Discovery {
        Discovery {
            domain_id,
            range: Range::Localhost,
        }
    }

    /// From `ROS_DOMAIN_ID` (default 0) and `ROS_AUTOMATIC_DISCOVERY_RANGE` (default
    /// `LOCALHOST`; `SUBNET` opts into the LAN; `OFF` and `SYSTEM_DEFAULT` are treated as
    /// `LOCALHOST`).
    ///
    /// # Errors
    /// [`Error::Env`] for a domain id that is not a number in 0..=232 or an unknown range.
    pub fn from_env() -> Result<Discovery, Error> {
        let d = Discovery::from_vars(
            std::env::var("ROS_DOMAIN_ID").ok().as_deref(),
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .ok()
                .as_deref(),
        )?;
        let peers = static_peers_from_env()?;
        if !peers.is_empty() && d.range == Range::Localhost {
            return Err(Error::Env(
                "ROS_STATIC_PEERS needs ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET: a loopback-only participant advertises no address a peer host could reach".into(),
            ));
        }
        Ok(d)
    }

    /// [`Discovery::from_env`] on given values (pure, for tests).
    ///
    /// # Errors
    /// As [`Discovery::from_env`].
    pub fn from_vars(domain: Option<&str>, range: Option<&str>) -> Result<Discovery, Error> {
        let domain_id = match domain.map(str::trim).filter(|s| !s.is_empty()) {
            None => 0,
            Some(s) => s
                .parse::<u16>()
                .ok()
                .filter(|&d| d <= MAX_DOMAIN_ID)
                .ok_or_else(|| Error::Env(format!("ROS_DOMAIN_ID={s:?} is not in 0..=232")))?,
        };
        let range = match range.map(str::trim).filter(|s| !s.is_empty()) {
            None => Range::Localhost,
            Some(r) => match r.to_ascii_uppercase().as_str() {
                "LOCALHOST" | "OFF" | "SYSTEM_DEFAULT" => Range::Localhost,
                "SUBNET" => Range::Subnet,
                _ => {
                    return Err(Error::Env(format!(
                        "ROS_AUTOMATIC_DISCOVERY_RANGE={r:?}: expected LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT"
                    )))
                }
            },
        };
        Ok(Discovery { domain_id, range })
    }

    /// A new DDS participant, and the ros2-client `Context` over it.
    ///
    /// # Errors
    /// [`Error::Dds`] when the participant cannot be created (ports taken, no loopback).
    pub fn context(&self) -> Result<Context, Error> {
        if std::env::var_os("ROS_LOCALHOST_ONLY").is_some() {
            static WARNED: std::sync::Once = std::sync::Once::new();
            WARNED.call_once(|| {
                tracing::warn!(
                    "ROS_LOCALHOST_ONLY is ignored (as in ROS 2 Kilted); use ROS_AUTOMATIC_DISCOVERY_RANGE"
                );
            });
        }
        let mut builder = rustdds::DomainParticipantBuilder::new(self.domain_id);
        let static_peers = match self.range {
            Range::Localhost => {
                builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
                Vec::new()
            }
            // Refused with its reason by `from_env`; here an unreadable list is no peers.
            Range::Subnet => static_peers_from_env().unwrap_or_default(),
        };
        crate::rendezvous::ensure(self.domain_id, static_peers);
        let dp = builder
            .build()
            .map_err(|e| Error::Dds(format!("creating a participant: {e}")))?;
        Context::from_domain_participant(dp)
            .map_err(|e| Error::Dds(format!("creating a context: {e}")))
    }
}

/// `ROS_STATIC_PEERS`, resolved once per process.
fn static_peers_from_env() -> Result<Vec<Ipv4Addr>, Error> {
    static PEERS: std::sync::OnceLock<Result<Vec<Ipv4Addr>, String>> = std::sync::OnceLock::new();
    PEERS
        .get_or_init(|| {
            static_peers(std::env::var("ROS_STATIC_PEERS").ok().as_deref()).map_err(|e| match e {
                Error::Env(why) => why,
                other => other.to_string(),
            })
        })
        .clone()
        .map_err(Error::Env)
}

/// The hosts of a `ROS_STATIC_PEERS` value: addresses or host names, separated by `;` (as
/// rcl reads it), each resolved to its IPv4 addresses. Blank entries are skipped.
///
/// # Errors
/// [`Error::Env`] for an entry that resolves to no IPv4 address (RustDDS here speaks IPv4),
/// or to this machine's loopback (those participants meet anyway).
pub fn static_peers(value: Option<&str>) -> Result<Vec<Ipv4Addr>, Error> {
    use std::net::ToSocketAddrs;
    let mut out = Vec::new();
    for entry in value.unwrap_or_default().split(';').map(str::trim) {
        if entry.is_empty() {
            continue;
        }
        let found: Vec<Ipv4Addr> = (entry, 0)
            .to_socket_addrs()
            .map_err(|e| Error::Env(format!("ROS_STATIC_PEERS: {entry:?}: {e}")))?
            .filter_map(|a| match a.ip() {
                std::net::IpAddr::V4(ip) => Some(ip),
                std::net::IpAddr::V6(_) => None,
            })
            .collect();
        if found.is_empty() {
            return Err(Error::Env(format!(
                "ROS_STATIC_PEERS: {entry:?} has no IPv4 address"
            )));
        }
        if found.iter().any(Ipv4Addr::is_loopback) {
            return Err(Error::Env(format!(
                "ROS_STATIC_PEERS: {entry:?} is this machine's loopback, which needs no static peer"
            )));
        }
        for ip in found {
            if !out.contains(&ip) {
                out.push(ip);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn defaults_to_domain_0_on_loopback() {
        assert_eq!(
            Discovery::from_vars(None, None).expect("valid"),
            Discovery::localhost(0)
        );
        assert_eq!(
            Discovery::from_vars(Some(""), Some("")).expect("valid"),
            Discovery::localhost(0)
        );
    }

    #[test]
    fn reads_domain_and_range() {
        let d = Discovery::from_vars(Some("42"), Some("subnet")).expect("valid");
        assert_eq!(d.domain_id, 42);
        assert_eq!(d.range, Range::Subnet);
        let d = Discovery::from_vars(Some("232"), Some("OFF")).expect("valid");
        assert_eq!(d.range, Range::Localhost);
        for (dom, range) in [
            (Some("233"), None),
            (Some("-1"), None),
            (Some("x"), None),
            (None, Some("LAN")),
        ] {
            assert!(matches!(
                Discovery::from_vars(dom, range),
                Err(Error::Env(_))
            ));
        }
    }

    #[test]
    fn reads_static_peers_as_rcl_does() {
        assert_eq!(static_peers(None).unwrap(), Vec::<Ipv4Addr>::new());
        assert_eq!(
            static_peers(Some(" 10.0.0.2; ;192.168.7.40;10.0.0.2")).unwrap(),
            vec![Ipv4Addr::new(10, 0, 0, 2), Ipv4Addr::new(192, 168, 7, 40)]
        );
        for bad in ["127.0.0.1", "::1", "127.0.0.5"] {
            assert!(
                matches!(static_peers(Some(bad)), Err(Error::Env(_))),
                "{bad} was accepted"
            );
        }
    }
}
