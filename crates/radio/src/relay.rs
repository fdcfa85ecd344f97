//! The relay: the only path between this process's network ("near") and a [`Host`] ("far").
//!
//! RustDDS on a loopback finds its peers by sending SPDP to the well-known ports of the first
//! [`SLOTS`] participant slots of its domain on `127.0.0.1`, and each participant takes the
//! lowest free slot. The participant slots are split: the near side's participants take
//! `0..near_slots`, the far side's `near_slots..SLOTS`. On each side the relay holds the RTPS
//! unicast ports (discovery and user traffic) of the other side's slots, so those slots are
//! taken there, and whatever a participant sends to one of them is carried across to the same
//! port on the other side, through the [`Link`].
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::link::{Channel, Conditions, Link, Schedule};
use crate::{Error, Host};

/// Participant slots RustDDS announces itself to on a loopback (its
/// `SPDP_LOCALHOST_PEER_COUNT`). The relay carries these slots' ports only, so a participant
/// beyond them is never found from the other side (the discovery rendezvous of its own side
/// does not cross the link).
pub const SLOTS: u16 = 12;

/// The RTPS unicast ports of participant slot `pid` in `domain` (RTPS 2.5 §9.6.2.3,
/// PB 7400, DG 250, PG 2, d1 10, d3 11): discovery, then user traffic.
pub fn ports_of_slot(domain: u16, pid: u16) -> [u16; 2] {
    let base = 7400 + 250 * domain + 2 * pid;
    [base + 10, base + 11]
}

/// Whether `d` is a discovery rendezvous' own announcement (`hetpatrol_shell::rendezvous`:
/// RTPS, vendor id 0x01fe). Each side of the link has a rendezvous of its own; one side's
/// announcement would only teach the other a locator, `127.0.0.1` and its port, that there
/// names the other rendezvous. So the relay keeps them on their side.
fn is_rendezvous_announcement(d: &[u8]) -> bool {
    d.len() >= 8 && &d[..4] == b"RTPS" && d[6..8] == [0x01, 0xfe]
}

/// How long a held-back datagram waits for a later one before it goes anyway.
const HOLD: Duration = Duration::from_millis(20);

/// A running relay; dropping it stops it.
#[derive(Debug)]
pub struct Relay {
    link: Arc<Link>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl Relay {
    /// Starts relaying domain `domain` between here (slots `0..near_slots`) and `far` (the
    /// rest), under `schedule` from now, calling `on_change(seconds, conditions)` whenever the
    /// conditions change (at the start too). `seed` fixes every fault decision.
    ///
    /// # Errors
    /// [`Error::Relay`] when `near_slots` leaves a side with none, or a port is taken (start
    /// the relay before any participant of the domain).
    pub fn start(
        far: &Host,
        domain: u16,
        near_slots: u16,
        schedule: Schedule,
        seed: u64,
        on_change: Box<dyn Fn(f64, Conditions) + Send>,
    ) -> Result<Relay, Error> {
        if !(1..SLOTS).contains(&near_slots) {
            return Err(Error::Relay(format!(
                "{near_slots} participant slots here leave none for one side (there are {SLOTS})"
            )));
        }
        let bind_all = |pids: std::ops::Range<u16>| -> Result<Vec<UdpSocket>, Error> {
            pids.flat_map(|pid| ports_of_slot(domain, pid))
                .map(|port| {
                    let s = UdpSocket::bind(SocketAddrV4::new(Ipv4Addr::LOCALHOST, port))
                        .map_err(|e| {
                            Error::Relay(format!(
                                "port {port} of domain {domain}: {e} (is a participant of this domain already running?)"
                            ))
                        })?;
                    s.set_read_timeout(Some(HOLD))
                        .map_err(|e| Error::Relay(format!("port {port}: {e}")))?;
                    Ok(s)
                })
                .collect()
        };
        // Here, the far side's slots; there, ours.
        let near = bind_all(near_slots..SLOTS)?;
        let far_socks = far.run_in(|| bind_all(0..near_slots))??;
        let near: Vec<Arc<UdpSocket>> = near.into_iter().map(Arc::new).collect();
        let far_socks: Vec<Arc<UdpSocket>> = far_socks.into_iter().map(Arc::new).collect();
        let link = Arc::new(Link::default());
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        // A datagram that came in on port p on one side leaves on the other side, to the
        // same port, from any relay socket there.
        let routes = near
            .iter()
            .map(|s| (s.clone(), far_socks[0].clone()))
            .chain(far_socks.iter().map(|s| (s.clone(), near[0].clone())));
        for (k, (inbound, outbound)) in routes.enumerate() {
            let port = inbound
                .local_addr()
                .map_err(|e| Error::Relay(e.to_string()))?
                .port();
            let to = SocketAddr::from((Ipv4Addr::LOCALHOST, port));
            let (link, stop) = (link.clone(), stop.clone());
            let mut channel = Channel::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k as u64);
            threads.push(
                std::thread::Builder::new()
                    .name(format!("relay {port}"))
                    .spawn(move || {
                        let mut buf = vec![0u8; 65_536];
                        while !stop.load(Ordering::Relaxed) {
                            let out = match inbound.recv(&mut buf) {
                                Ok(n) if is_rendezvous_announcement(&buf[..n]) => continue,
                                Ok(n) => {
                                    channel.pass(&link.conditions(), buf[..n].to_vec(), &link.stats)
                                }
                                Err(e)
                                    if matches!(
                                        e.kind(),
                                        std::io::ErrorKind::WouldBlock
                                            | std::io::ErrorKind::TimedOut
                                    ) =>
                                {
                                    channel.flush(&link.stats).into_iter().collect()
                                }
                                Err(e) => {
                                    tracing::warn!("relay port {port}: {e}");
                                    continue;
                                }
                            };
                            for d in out {
                                if let Err(e) = outbound.send_to(&d, to) {
                                    // The far side's participant may be gone: a lost datagram.
                                    tracing::trace!("relay port {port}: {e}");
                                }
                            }
                        }
                    })
                    .map_err(|e| Error::Relay(format!("starting a thread: {e}")))?,
            );
        }
        threads.push(drive(schedule, link.clone(), stop.clone(), on_change)?);
        Ok(Relay {
            link,
            stop,
            threads,
        })
    }

    /// The link and its counters.
    pub fn link(&self) -> &Link {
        &self.link
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// Applies `schedule` to `link` as time passes.
fn drive(
    schedule: Schedule,
    link: Arc<Link>,
    stop: Arc<AtomicBool>,
    on_change: Box<dyn Fn(f64, Conditions) + Send>,
) -> Result<JoinHandle<()>, Error> {
    let t0 = Instant::now();
    link.set(schedule.at(0.0));
    on_change(0.0, link.conditions());
    let mut times = schedule.times().into_iter().filter(|t| *t > 0.0);
    std::thread::Builder::new()
        .name("link schedule".into())
        .spawn(move || {
            let mut next = times.next();
            while !stop.load(Ordering::Relaxed) {
                match next {
                    Some(t) if t0.elapsed().as_secs_f64() >= t => {
                        let c = schedule.at(t);
                        link.set(c);
                        on_change(t, c);
                        next = times.next();
                    }
                    _ => std::thread::sleep(Duration::from_millis(10)),
                }
            }
        })
        .map_err(|e| Error::Relay(format!("starting a thread: {e}")))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn slot_ports_follow_the_rtps_defaults() {
        // RTPS 2.5 §9.6.2.3: domain 0, participant 0 listens on 7410 (metatraffic) and
        // 7411 (user); each participant adds 2, each domain 250.
        assert_eq!(ports_of_slot(0, 0), [7410, 7411]);
        assert_eq!(ports_of_slot(0, 3), [7416, 7417]);
        assert_eq!(ports_of_slot(1, 0), [7660, 7661]);
    }

    #[test]
    fn datagrams_cross_to_the_same_port_and_stop_when_the_link_is_down() {
        let far = match Host::new("far") {
            Ok(h) => h,
            Err(e) => {
                eprintln!("skipped: {e}");
                return;
            }
        };
        let domain = 201;
        // A "participant" in slot 0 here and one in slot 1 on the far host.
        let near_rx = UdpSocket::bind(("127.0.0.1", ports_of_slot(domain, 0)[1])).unwrap();
        let far_rx = far
            .run_in(|| UdpSocket::bind(("127.0.0.1", ports_of_slot(domain, 1)[1])))
            .unwrap()
            .unwrap();
        for s in [&near_rx, &far_rx] {
            s.set_read_timeout(Some(Duration::from_millis(500)))
                .unwrap();
        }
        let schedule = Schedule::parse(&["0.6:down"]).unwrap();
        let relay = Relay::start(&far, domain, 1, schedule, 1, Box::new(|_, _| {})).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        tx.send_to(b"to far", ("127.0.0.1", ports_of_slot(domain, 1)[1]))
            .unwrap();
        let mut buf = [0u8; 16];
        let n = far_rx.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"to far");
        // A rendezvous' announcement (vendor 0x01fe) stays on its side, uncounted.
        tx.send_to(
            b"RTPS\x02\x05\x01\xfe rest",
            ("127.0.0.1", ports_of_slot(domain, 1)[1]),
        )
        .unwrap();
        let far_tx = far
            .run_in(|| UdpSocket::bind("127.0.0.1:0"))
            .unwrap()
            .unwrap();
        far_tx
            .send_to(b"to near", ("127.0.0.1", ports_of_slot(domain, 0)[1]))
            .unwrap();
        let n = near_rx.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"to near");
        // what the far side read after "to far" was not the announcement
        far_rx
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        assert!(
            far_rx.recv(&mut buf).is_err(),
            "carried a rendezvous announcement"
        );
        far_rx
            .set_read_timeout(Some(Duration::from_millis(500)))
            .unwrap();
        // The far side's slots are taken here: a participant would skip them.
        assert!(UdpSocket::bind(("127.0.0.1", ports_of_slot(domain, 1)[0])).is_err());
        std::thread::sleep(Duration::from_millis(800));
        tx.send_to(b"lost", ("127.0.0.1", ports_of_slot(domain, 1)[1]))
            .unwrap();
        assert!(far_rx.recv(&mut buf).is_err(), "passed a partition");
        let [offered, delivered, lost, blocked, ..] = relay.link().stats.totals();
        assert_eq!((offered, delivered, lost, blocked), (3, 2, 0, 1));
    }
}
