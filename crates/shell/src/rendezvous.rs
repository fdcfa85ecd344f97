//! The discovery rendezvous: any number of participants on one machine find each other on a
//! loopback without multicast.
//!
//! RustDDS 0.15.1 announces itself (SPDP) by unicast to the first 12 participant slots of its
//! domain on `127.0.0.1`, Fast DDS with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` to the first
//! 32, and neither can be given more peers. Two participants that both took a later slot (the
//! thirteenth node of a fleet, or a fleet started after a dozen ROS tools) never meet.
//!
//! The rendezvous closes that gap the way a discovery server does, on the wire alone:
//! - it listens on one port of the domain's block that the RTPS port mapping leaves unused
//!   ([`port`]: PB + DG·domain + 9), bound on `127.0.0.1` only;
//! - it announces itself every second to every slot in use (of 0..120) as a participant with
//!   only the SPDP endpoints, so every participant, of any vendor, adds it to the peers it
//!   announces itself to;
//! - it passes each participant's announcement on to every other participant it knows, and
//!   gives a newcomer the announcements of all the others. Each side then knows the other's
//!   locators, and discovery of endpoints and all data go directly between them.
//!
//! Every process with a participant runs a candidate ([`ensure`]), one per domain and network
//! namespace: the first to bind the port serves; the others try again every 2 s and take over
//! within that when it exits. [`Rendezvous`] is its pure core.
//!
//! **Static peers** (`ROS_STATIC_PEERS`, with `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`): the
//! rendezvous also passes this machine's announcements on to each peer host, at its first 32
//! slots and its rendezvous port, and a peer host's newcomer gets all of them at once. The
//! peers' own announcements reach this machine's first 32 slots from their rendezvous (or
//! their DDS), never relayed over loopback here. Unless peers are named it sends to loopback
//! addresses only, and listens on loopback only.
use std::collections::{BTreeSet, HashMap};
use std::net::{Ipv4Addr, SocketAddrV4, UdpSocket};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::spdp::{self, Prefix};

/// Participant slots a domain's ports have room for (RTPS 2.5 §9.6.2.3).
pub const SLOTS: u16 = 120;

/// How often the rendezvous announces itself.
pub const ANNOUNCE_PERIOD: Duration = Duration::from_secs(1);

/// How long participants keep the rendezvous without news from it.
const LEASE: Duration = Duration::from_secs(10);

/// How often every known announcement is passed on again, for one lost on the way.
const REFRESH_PERIOD: Duration = Duration::from_secs(30);

/// How often a candidate tries to take the port.
const RETRY: Duration = Duration::from_secs(2);

/// How recently a participant must have been heard to be introduced to others: two and a
/// half of RustDDS's announcement periods (10 s; Fast DDS's is 3 s). One silent that long has
/// most likely gone without a word (killed), and a newcomer that never met it should not
/// wait on it for the rest of its lease.
const FRESH: Duration = Duration::from_secs(25);

/// The slots of a static peer host that the announcements go to: as many as Fast DDS
/// announces itself to there.
pub const STATIC_PEER_SLOTS: u16 = 32;

/// The rendezvous port of `domain`: offset 9 of its block of 250 ports, which the RTPS port
/// mapping leaves free (0 and 1 are multicast, 10 and up the participants' unicast ports).
pub const fn port(domain: u16) -> u16 {
    7400 + 250 * domain + 9
}

/// The SPDP port of participant slot `pid` in `domain` (PB + DG·domain + d1 + PG·pid);
/// `None` past 65535, where the last domains run out of ports before slot 120.
pub fn slot_port(domain: u16, pid: u16) -> Option<u16> {
    u16::try_from(7410 + 250 * u32::from(domain) + 2 * u32::from(pid)).ok()
}

/// A participant the rendezvous has heard.
#[derive(Debug)]
struct Peer {
    /// Its loopback discovery locators: the only places the rendezvous sends it anything
    /// (none for a participant of a static peer host).
    at: Vec<SocketAddrV4>,
    /// It was heard from this machine (over loopback), not from a static peer host.
    local: bool,
    /// Its latest announcement, addressed to everyone.
    datagram: Vec<u8>,
    /// That announcement's parameters, to tell news from a repeat.
    parameters: Vec<u8>,
    heard: Instant,
    expires: Instant,
}

impl Peer {
    fn fresh(&self, now: Instant) -> bool {
        now.saturating_duration_since(self.heard) < FRESH
    }
}

/// The rendezvous' state: who it has heard, and what to send whom. No I/O.
#[derive(Debug)]
pub struct Rendezvous {
    prefix: Prefix,
    domain: u16,
    at: SocketAddrV4,
    peers: HashMap<Prefix, Peer>,
    static_peers: Vec<Ipv4Addr>,
    sn: u32,
    next_refresh: Option<Instant>,
}

/// A datagram to send, and where.
pub type Send = (SocketAddrV4, Vec<u8>);

impl Rendezvous {
    /// A rendezvous `prefix` for `domain`, listening at `at`, passing announcements on to
    /// `static_peers` too.
    pub fn new(
        prefix: Prefix,
        domain: u16,
        at: SocketAddrV4,
        static_peers: Vec<Ipv4Addr>,
    ) -> Rendezvous {
        Rendezvous {
            prefix,
            domain,
            at,
            peers: HashMap::new(),
            static_peers,
            sn: 0,
            next_refresh: None,
        }
    }

    /// The participants it knows now.
    pub fn peers(&self) -> BTreeSet<Prefix> {
        self.peers.keys().copied().collect()
    }

    /// The destinations of a static peer host: its first slots and its rendezvous.
    fn static_peer_ports(&self, host: Ipv4Addr) -> impl Iterator<Item = SocketAddrV4> + '_ {
        (0..STATIC_PEER_SLOTS)
            .filter_map(|pid| slot_port(self.domain, pid))
            .chain([port(self.domain)])
            .map(move |p| SocketAddrV4::new(host, p))
    }

    /// Whether datagrams from `from` are heard at all: this machine, or a static peer.
    fn hears(&self, from: Ipv4Addr) -> bool {
        from.is_loopback() || self.static_peers.contains(&from)
    }

    /// A datagram arrived at `now` from `from`: what to send on.
    pub fn heard(&mut self, now: Instant, from: Ipv4Addr, datagram: &[u8]) -> Vec<Send> {
        if !self.hears(from) {
            return Vec::new();
        }
        let Some(a) = spdp::read(datagram) else {
            return Vec::new();
        };
        if a.prefix == self.prefix {
            return Vec::new();
        }
        let local = from.is_loopback();
        if a.leaving {
            self.peers.remove(&a.prefix);
            return Vec::new();
        }
        let mut everyone = datagram.to_vec();
        spdp::to_everyone(&mut everyone);
        // A peer host's participant advertises its own loopback too: never ours to reach.
        let at: Vec<SocketAddrV4> = if local {
            a.metatraffic
                .iter()
                .copied()
                .filter(|l| l.ip().is_loopback())
                .collect()
        } else {
            Vec::new()
        };
        let expires = now + a.lease;
        let mut out = Vec::new();
        let news = match self.peers.get_mut(&a.prefix) {
            Some(p) => {
                let changed = p.parameters != a.parameters;
                p.at = at;
                p.datagram = everyone;
                p.parameters = a.parameters;
                p.heard = now;
                p.expires = expires;
                changed
            }
            None => {
                // A newcomer hears of everyone at once; a peer host's newcomer, of everyone
                // here.
                for other in self.peers.values().filter(|o| o.fresh(now) && o.local) {
                    if local {
                        out.extend(at.iter().map(|&to| (to, other.datagram.clone())));
                    } else {
                        out.extend(
                            self.static_peer_ports(from)
                                .map(|to| (to, other.datagram.clone())),
                        );
                    }
                }
                self.peers.insert(
                    a.prefix,
                    Peer {
                        at,
                        local,
                        datagram: everyone,
                        parameters: a.parameters,
                        heard: now,
                        expires,
                    },
                );
                true
            }
        };
        if news {
            out.extend(self.pass_on(&a.prefix));
        } else if local {
            // A radio link loses what a loopback does not: every announcement of this
            // machine goes to the peer hosts, news or not (one per participant per 10 s).
            out.extend(self.to_static_peers(&a.prefix));
        }
        out
    }

    /// `prefix`'s announcement to every static peer host.
    fn to_static_peers(&self, prefix: &Prefix) -> Vec<Send> {
        let Some(p) = self.peers.get(prefix) else {
            return Vec::new();
        };
        self.static_peers
            .iter()
            .flat_map(|&host| self.static_peer_ports(host))
            .map(|to| (to, p.datagram.clone()))
            .collect()
    }

    /// For one of this machine's participants, its announcement to every other participant
    /// here and to every static peer host.
    ///
    /// A peer host's announcements are never passed on here: RustDDS takes a participant
    /// whose announcement came from a loopback address for one on its own host, and would
    /// then send to its advertised `127.0.0.1`, that is to itself. They reach this machine's
    /// first 32 slots directly, from the peer host's rendezvous.
    fn pass_on(&self, prefix: &Prefix) -> Vec<Send> {
        let Some(p) = self.peers.get(prefix).filter(|p| p.local) else {
            return Vec::new();
        };
        let mut out: Vec<Send> = self
            .peers
            .iter()
            .filter(|(other, _)| *other != prefix)
            .flat_map(|(_, o)| o.at.iter().map(|&to| (to, p.datagram.clone())))
            .collect();
        out.extend(self.to_static_peers(prefix));
        out
    }

    /// The periodic work at `now`: forget the peers whose lease ran out, announce itself to
    /// every slot (of those in `bound`, the UDP ports bound here, where that is known) and
    /// every known peer, and now and then pass every announcement on again.
    pub fn tick(&mut self, now: Instant, bound: Option<&BTreeSet<u16>>) -> Vec<Send> {
        self.peers.retain(|_, p| p.expires > now);
        self.sn = self.sn.wrapping_add(1);
        let me = spdp::announcement(&self.prefix, self.domain, self.at, LEASE, self.sn);
        let mut to: BTreeSet<SocketAddrV4> = (0..SLOTS)
            .filter_map(|pid| slot_port(self.domain, pid))
            .filter(|port| bound.is_none_or(|b| b.contains(port)))
            .map(|port| SocketAddrV4::new(Ipv4Addr::LOCALHOST, port))
            .collect();
        to.extend(self.peers.values().flat_map(|p| p.at.iter().copied()));
        let mut out: Vec<Send> = to.into_iter().map(|a| (a, me.clone())).collect();
        let refresh = self.next_refresh.get_or_insert(now + REFRESH_PERIOD);
        if now >= *refresh {
            *refresh = now + REFRESH_PERIOD;
            let prefixes: Vec<Prefix> = self
                .peers
                .iter()
                .filter(|(_, p)| p.fresh(now))
                .map(|(k, _)| *k)
                .collect();
            for p in prefixes {
                out.extend(self.pass_on(&p));
            }
        }
        out
    }
}

/// The (domain, network namespace) pairs this process runs a candidate for.
static CANDIDATES: Mutex<BTreeSet<(u16, u64)>> = Mutex::new(BTreeSet::new());

/// The calling thread's network namespace (its inode), 0 where that cannot be read.
fn network_namespace() -> u64 {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/thread-self/ns/net").map_or(0, |m| m.ino())
}

/// Runs a rendezvous candidate for `domain` in this process and the caller's network
/// namespace, once; a no-op after the first call for them, and when
/// `HETPATROL_RENDEZVOUS=off`. With `static_peers` (`ROS_STATIC_PEERS`) named, it listens on
/// every interface, for their rendezvous; without, on loopback only.
pub fn ensure(domain: u16, static_peers: Vec<Ipv4Addr>) {
    if std::env::var("HETPATROL_RENDEZVOUS").is_ok_and(|v| v.eq_ignore_ascii_case("off")) {
        return;
    }
    let Ok(mut running) = CANDIDATES.lock() else {
        return;
    };
    let key = (domain, network_namespace());
    if !running.insert(key) {
        return;
    }
    // A thread starts in its creator's network namespace: the caller's.
    let spawned = std::thread::Builder::new()
        .name(format!("rendezvous {domain}"))
        .spawn(move || candidate(domain, &static_peers));
    if let Err(e) = spawned {
        tracing::warn!(domain, "no discovery rendezvous candidate: {e}");
        running.remove(&key);
    }
}

fn candidate(domain: u16, static_peers: &[Ipv4Addr]) {
    let bind_at = if !static_peers.is_empty() {
        Ipv4Addr::UNSPECIFIED
    } else {
        Ipv4Addr::LOCALHOST
    };
    let at = SocketAddrV4::new(Ipv4Addr::LOCALHOST, port(domain));
    let mut complained = false;
    loop {
        match UdpSocket::bind(SocketAddrV4::new(bind_at, at.port())) {
            Ok(socket) => {
                tracing::debug!(
                    domain,
                    port = at.port(),
                    "serving as the discovery rendezvous"
                );
                if let Err(e) = serve(&socket, domain, at, static_peers) {
                    tracing::warn!(domain, "the discovery rendezvous stopped: {e}");
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => {}
            Err(e) => {
                if !complained {
                    tracing::warn!(
                        domain,
                        port = at.port(),
                        "no discovery rendezvous here: {e}"
                    );
                    complained = true;
                }
            }
        }
        std::thread::sleep(RETRY);
    }
}

/// The UDP ports bound in the calling thread's network namespace (Linux's
/// `/proc/thread-self/net/udp`), `None` where that cannot be read. Announcing only to slots
/// in use keeps an idle domain's rendezvous from sending 120 datagrams a second to nobody.
fn bound_udp_ports() -> Option<BTreeSet<u16>> {
    let table = std::fs::read_to_string("/proc/thread-self/net/udp").ok()?;
    Some(ports_in_udp_table(&table))
}

/// The local ports of a `/proc/net/udp` table: a header line, then one socket a line,
/// `  0: 00000000:1D0A 00000000:0000 07 …` (address and port in hex).
fn ports_in_udp_table(table: &str) -> BTreeSet<u16> {
    table
        .lines()
        .skip(1)
        .filter_map(|l| l.split_whitespace().nth(1)?.split(':').nth(1))
        .filter_map(|hex| u16::from_str_radix(hex, 16).ok())
        .collect()
}

/// A prefix no other participant has: this process, this instant.
fn fresh_prefix() -> Prefix {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let mut p = [0u8; 12];
    p[..2].copy_from_slice(&[0x01, 0xfe]);
    p[2..6].copy_from_slice(&std::process::id().to_le_bytes());
    p[6..].copy_from_slice(&nanos.to_le_bytes()[..6]);
    p
}

fn serve(
    socket: &UdpSocket,
    domain: u16,
    at: SocketAddrV4,
    static_peers: &[Ipv4Addr],
) -> std::io::Result<()> {
    socket.set_read_timeout(Some(Duration::from_millis(100)))?;
    let mut rendezvous = Rendezvous::new(fresh_prefix(), domain, at, static_peers.to_vec());
    let mut buf = vec![0u8; 65_536];
    let mut next_tick = Instant::now();
    loop {
        let now = Instant::now();
        let mut sends = Vec::new();
        if now >= next_tick {
            next_tick = now + ANNOUNCE_PERIOD;
            sends = rendezvous.tick(now, bound_udp_ports().as_ref());
        }
        match socket.recv_from(&mut buf) {
            Ok((n, std::net::SocketAddr::V4(from))) => {
                sends.extend(rendezvous.heard(Instant::now(), *from.ip(), &buf[..n]));
            }
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                        | std::io::ErrorKind::ConnectionRefused
                ) => {}
            Err(e) => return Err(e),
        }
        for (to, datagram) in sends {
            // The core sends only to loopback and the static peers; this is the last guard.
            if to.ip().is_loopback() || static_peers.contains(to.ip()) {
                let _ = socket.send_to(&datagram, to);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOMAIN: u16 = 3;
    const LO: Ipv4Addr = Ipv4Addr::LOCALHOST;

    fn me() -> Rendezvous {
        Rendezvous::new(
            [9; 12],
            DOMAIN,
            SocketAddrV4::new(Ipv4Addr::LOCALHOST, port(DOMAIN)),
            Vec::new(),
        )
    }

    /// A participant `n`'s announcement, listening at `ip:port`, written with the rendezvous'
    /// own writer (its reader is tested against hand-made bytes in `spdp`).
    fn participant(n: u8, ip: Ipv4Addr, port: u16) -> Vec<u8> {
        spdp::announcement(
            &[n; 12],
            DOMAIN,
            SocketAddrV4::new(ip, port),
            Duration::from_secs(50),
            1,
        )
    }

    fn to_port(sends: &[Send], port: u16) -> usize {
        sends.iter().filter(|(a, _)| a.port() == port).count()
    }

    #[test]
    fn the_ports_follow_the_rtps_mapping() {
        // RTPS 2.5 §9.6.2.3: domain 0, participant 0 discovers on 7410; domain 1 starts at 7650.
        assert_eq!(slot_port(0, 0), Some(7410));
        assert_eq!(slot_port(1, 2), Some(7664));
        assert_eq!(port(0), 7409);
        // domain 0's last slot ends before domain 1's block and its rendezvous port
        assert_eq!(slot_port(0, SLOTS - 1), Some(7648));
        assert!(port(1) > 7649);
        // domain 232 starts at 65400: its slot 62 is the last one in 16 bits
        assert_eq!(slot_port(232, 62), Some(65534));
        assert_eq!(slot_port(232, 63), None);
    }

    #[test]
    fn reads_the_bound_ports_of_a_udp_table() {
        let table = "   sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode ref pointer drops
  113: 00000000:1CF2 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 51234 2 0000000000000000 0
  114: 0100007F:1CF1 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 51240 2 0000000000000000 0
";
        // 0x1CF2 = 7410 (domain 0, slot 0), 0x1CF1 = 7409 (its rendezvous)
        assert_eq!(ports_in_udp_table(table), BTreeSet::from([7409, 7410]));
        assert!(ports_in_udp_table("header only\n").is_empty());
    }

    #[test]
    fn a_newcomer_hears_of_everyone_and_everyone_of_it() {
        let now = Instant::now();
        let mut r = me();
        let a = participant(1, Ipv4Addr::LOCALHOST, 8001);
        assert!(r.heard(now, LO, &a).is_empty(), "nobody to tell yet");
        let b = participant(2, Ipv4Addr::LOCALHOST, 8002);
        let sends = r.heard(now, LO, &b);
        // b gets a's announcement, a gets b's
        assert_eq!(sends.len(), 2);
        assert!(sends.contains(&(SocketAddrV4::new(Ipv4Addr::LOCALHOST, 8002), a.clone())));
        assert!(sends.contains(&(SocketAddrV4::new(Ipv4Addr::LOCALHOST, 8001), b.clone())));
        // a repeat is not news
        assert!(r.heard(now, LO, &b).is_empty());
        assert_eq!(r.peers(), BTreeSet::from([[1; 12], [2; 12]]));
    }

    #[test]
    fn it_never_sends_off_loopback_nor_to_itself() {
        let now = Instant::now();
        let mut r = me();
        r.heard(
            now,
            LO,
            &participant(1, Ipv4Addr::new(192, 168, 1, 5), 8001),
        );
        let sends = r.heard(now, LO, &participant(2, Ipv4Addr::LOCALHOST, 8002));
        assert_eq!(to_port(&sends, 8001), 0);
        assert_eq!(
            to_port(&sends, 8002),
            1,
            "the loopback one still hears of the other"
        );
        let own = spdp::announcement(
            &[9; 12],
            DOMAIN,
            SocketAddrV4::new(Ipv4Addr::LOCALHOST, 1),
            LEASE,
            1,
        );
        assert!(r.heard(now, LO, &own).is_empty());
        assert!(r.heard(now, LO, b"not rtps at all").is_empty());
        assert!(r
            .tick(now, None)
            .iter()
            .all(|(a, _)| a.ip().is_loopback() && a.port() != port(DOMAIN)));
    }

    #[test]
    fn it_announces_itself_to_every_slot_and_forgets_the_silent() {
        let now = Instant::now();
        let mut r = me();
        r.heard(now, LO, &participant(1, Ipv4Addr::LOCALHOST, 8001));
        let sends = r.tick(now, None);
        assert_eq!(sends.len(), usize::from(SLOTS) + 1);
        assert_eq!(to_port(&sends, slot_port(DOMAIN, 0).unwrap()), 1);
        assert_eq!(to_port(&sends, slot_port(DOMAIN, SLOTS - 1).unwrap()), 1);
        assert_eq!(to_port(&sends, 8001), 1);
        let a = spdp::read(&sends[0].1).expect("its own announcement");
        assert_eq!(a.prefix, [9; 12]);
        // where the bound ports are known, only the slots in use
        let bound = BTreeSet::from([slot_port(DOMAIN, 3).unwrap(), 8001, 9999]);
        let sends = r.tick(now, Some(&bound));
        assert_eq!(sends.len(), 2);
        assert_eq!(to_port(&sends, slot_port(DOMAIN, 3).unwrap()), 1);
        assert_eq!(to_port(&sends, 8001), 1);
        r.tick(now + Duration::from_secs(51), None);
        assert!(r.peers().is_empty(), "a lease of 50 s ran out");
    }

    #[test]
    fn a_newcomer_is_not_introduced_to_one_long_silent() {
        let t0 = Instant::now();
        let mut r = me();
        r.heard(t0, LO, &participant(1, Ipv4Addr::LOCALHOST, 8001));
        r.heard(t0, LO, &participant(2, Ipv4Addr::LOCALHOST, 8002));
        let later = t0 + Duration::from_secs(26);
        // 2 is heard again; 1 has been silent for 26 s, within its lease of 50 s
        r.heard(later, LO, &participant(2, Ipv4Addr::LOCALHOST, 8002));
        let sends = r.heard(later, LO, &participant(3, Ipv4Addr::LOCALHOST, 8003));
        let to_3: Vec<_> = sends.iter().filter(|(a, _)| a.port() == 8003).collect();
        assert_eq!(to_3.len(), 1, "only 2 is introduced");
        assert_eq!(spdp::read(&to_3[0].1).unwrap().prefix, [2; 12]);
        // 1 still hears of the newcomer: it may yet be alive
        assert_eq!(to_port(&sends, 8001), 1);
    }

    #[test]
    fn a_leaving_participant_is_forgotten() {
        let now = Instant::now();
        let mut r = me();
        let mut leaving = participant(1, Ipv4Addr::LOCALHOST, 8001);
        r.heard(now, LO, &leaving);
        // the DATA flags: key only, no data
        leaving[21] = 0x01 | 0x08;
        r.heard(now, LO, &leaving);
        assert!(r.peers().is_empty());
    }

    #[test]
    fn static_peer_hosts_hear_of_this_machine_and_it_of_them() {
        let now = Instant::now();
        let host = Ipv4Addr::new(10, 77, 0, 2);
        let mut r = Rendezvous::new(
            [9; 12],
            DOMAIN,
            SocketAddrV4::new(Ipv4Addr::LOCALHOST, port(DOMAIN)),
            vec![host],
        );
        let here = participant(1, Ipv4Addr::LOCALHOST, 8001);
        let sends = r.heard(now, LO, &here);
        // to the peer host's first 32 slots and its rendezvous, nowhere else
        assert_eq!(sends.len(), usize::from(STATIC_PEER_SLOTS) + 1);
        assert!(sends.iter().all(|(a, d)| *a.ip() == host && *d == here));
        assert!(sends.iter().any(|(a, _)| a.port() == port(DOMAIN)));
        assert!(sends
            .iter()
            .any(|(a, _)| Some(a.port()) == slot_port(DOMAIN, 31)));
        // a repeat is no news here, but goes to the peer host again
        let again = r.heard(now, LO, &here);
        assert_eq!(again.len(), usize::from(STATIC_PEER_SLOTS) + 1);
        assert!(again.iter().all(|(a, _)| *a.ip() == host));

        // A participant there advertises its own loopback: never a destination here. Nor is
        // its announcement passed on here over loopback, which would make RustDDS take it
        // for a participant of this machine (the peer host's rendezvous sends it here).
        let there = participant(7, Ipv4Addr::LOCALHOST, 9001);
        let sends = r.heard(now, host, &there);
        assert!(sends.iter().all(|(a, _)| !a.ip().is_loopback()));
        // ... and it, a newcomer there, hears of participant 1, at its host
        let to_there: Vec<_> = sends.iter().filter(|(a, _)| *a.ip() == host).collect();
        assert_eq!(to_there.len(), usize::from(STATIC_PEER_SLOTS) + 1);
        assert!(to_there.iter().all(|(_, d)| *d == here));
        // nothing of the peer host is sent back to it
        assert!(!sends.iter().any(|(a, d)| *a.ip() == host && *d == there));

        // anyone else off this machine is not heard
        let stranger = participant(8, Ipv4Addr::new(10, 77, 0, 3), 9002);
        assert!(r
            .heard(now, Ipv4Addr::new(10, 77, 0, 3), &stranger)
            .is_empty());
        assert_eq!(r.peers(), BTreeSet::from([[1; 12], [7; 12]]));
    }
}
