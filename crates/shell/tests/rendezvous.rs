//! The discovery rendezvous against real RustDDS participants on a loopback (without
//! multicast where the suite runs in its private network namespace): its reading of what
//! RustDDS announces, RustDDS's answer to its announcement, two participants beyond the 12
//! slots RustDDS announces itself to, which meet only through it, and two hosts on a link
//! without multicast, which meet only as each other's static peers.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::{Ipv4Addr, SocketAddrV4, UdpSocket};
use std::time::{Duration, Instant};

use hetpatrol_shell::rendezvous::{self, slot_port};
use hetpatrol_shell::spdp;
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, QosPolicyBuilder, RTPSEntity, TopicKind,
};

/// This binary's domains (no other test uses them).
const READ: u16 = 207;
const MEET: u16 = 208;
const APART: u16 = 209;
const PEERS: u16 = 204;

fn participant(domain: u16) -> DomainParticipant {
    DomainParticipantBuilder::new(domain)
        .with_only_networks([Ipv4Addr::LOCALHOST])
        .build()
        .expect("a loopback participant")
}

fn prefix_of(p: &DomainParticipant) -> spdp::Prefix {
    p.guid().prefix.as_ref().try_into().unwrap()
}

/// Datagrams at `socket` until `until` holds for one of them, or `within` passes.
fn wait_for(socket: &UdpSocket, within: Duration, until: impl Fn(&[u8]) -> bool) -> bool {
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let end = Instant::now() + within;
    let mut buf = vec![0; 65_536];
    while Instant::now() < end {
        if let Ok((n, _)) = socket.recv_from(&mut buf) {
            if until(&buf[..n]) {
                return true;
            }
        }
    }
    false
}

#[test]
fn it_reads_what_rustdds_announces_and_rustdds_answers_its_announcement() {
    // Slot 11 is ours, so the participant takes slot 0 and announces itself to us.
    let slot_11 = UdpSocket::bind((Ipv4Addr::LOCALHOST, slot_port(READ, 11).unwrap())).unwrap();
    let p = participant(READ);
    assert_eq!(p.participant_id(), 0);
    let its_port = slot_port(READ, 0).unwrap();
    let heard = wait_for(&slot_11, Duration::from_secs(5), |d| {
        spdp::read(d).is_some_and(|a| {
            a.prefix == prefix_of(&p)
                && a.metatraffic
                    .contains(&SocketAddrV4::new(Ipv4Addr::LOCALHOST, its_port))
                && a.lease == Duration::from_secs(50)
                && !a.leaving
        })
    });
    assert!(
        heard,
        "no announcement read with the participant's GUID, port and lease"
    );

    // A port that is no slot: RustDDS sends there only if it took our announcement in.
    let ours = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
    let at = match ours.local_addr().unwrap() {
        std::net::SocketAddr::V4(a) => a,
        other => panic!("{other}"),
    };
    let me = spdp::announcement(&[0x42; 12], READ, at, Duration::from_secs(10), 1);
    ours.send_to(&me, (Ipv4Addr::LOCALHOST, its_port)).unwrap();
    let answered = wait_for(&ours, Duration::from_secs(5), |d| {
        spdp::read(d).is_some_and(|a| a.prefix == prefix_of(&p))
    });
    assert!(
        answered,
        "RustDDS did not announce itself to the rendezvous' port"
    );
}

/// Twelve participants fill the slots RustDDS announces itself to; a thirteenth writes a
/// topic, a fourteenth looks for its writer for `within`.
fn beyond_the_slots(domain: u16, within: Duration) -> bool {
    let _fillers: Vec<DomainParticipant> = (0..12).map(|_| participant(domain)).collect();
    let writer_side = participant(domain);
    let reader_side = participant(domain);
    assert!(writer_side.participant_id() >= 12 && reader_side.participant_id() >= 12);
    let _writer = probe_writer(&writer_side);
    sees_probe_writer(&reader_side, within)
}

/// A writer of the probe topic on `p`.
fn probe_writer(p: &DomainParticipant) -> impl Sized {
    let qos = QosPolicyBuilder::new().build();
    let topic = p
        .create_topic(
            "rendezvous_probe".to_owned(),
            "std_msgs::msg::dds_::UInt32_".to_owned(),
            &qos,
            TopicKind::NoKey,
        )
        .unwrap();
    p.create_publisher(&qos)
        .unwrap()
        .create_datawriter_no_key_cdr::<u32>(&topic, None)
        .unwrap()
}

/// Whether `p` learns of a probe writer within `within`.
fn sees_probe_writer(p: &DomainParticipant, within: Duration) -> bool {
    let end = Instant::now() + within;
    while Instant::now() < end {
        if p.discovered_writers()
            .iter()
            .any(|w| w.publication_topic_data.topic_name == "rendezvous_probe")
        {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
}

#[test]
fn participants_beyond_the_twelfth_slot_meet_through_the_rendezvous() {
    rendezvous::ensure(MEET, Vec::new());
    let t0 = Instant::now();
    assert!(
        beyond_the_slots(MEET, Duration::from_secs(15)),
        "slots 12 and 13 never met, rendezvous running"
    );
    eprintln!("met after {:.1} s", t0.elapsed().as_secs_f64());
}

#[test]
fn without_it_they_do_not() {
    // The control: the same participants, no rendezvous on this domain. RustDDS re-announces
    // every 10 s; two of its periods and more.
    assert!(
        !beyond_the_slots(APART, Duration::from_secs(22)),
        "slots 12 and 13 met without a rendezvous: is multicast on for lo?"
    );
}

/// Two hosts (network namespaces) joined by a veth link with multicast off, 10.77.0.1 and
/// 10.77.0.2, `SUBNET` participants on each: with each other as static peers, a writer on one
/// is found from the other; without, it is not. `None` where namespaces cannot be made.
fn across_a_link(static_peers: bool, within: Duration) -> Option<bool> {
    let (Ok(a), Ok(b)) = (
        hetpatrol_radio::Host::new("peer_a"),
        hetpatrol_radio::Host::new("peer_b"),
    ) else {
        eprintln!("skipping: no network namespaces here (needs root)");
        return None;
    };
    let ip = |host: &hetpatrol_radio::Host, args: &str| {
        let net = format!("--net={}", host.path().display());
        let out = std::process::Command::new("nsenter")
            .arg(&net)
            .arg("ip")
            .args(args.split_whitespace())
            .output()
            .expect("nsenter ip");
        assert!(
            out.status.success(),
            "ip {args}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    ip(
        &a,
        &format!(
            "link add va type veth peer name vb netns {}",
            b.path().display()
        ),
    );
    for (host, dev, addr) in [(&a, "va", "10.77.0.1/24"), (&b, "vb", "10.77.0.2/24")] {
        ip(host, &format!("addr add {addr} dev {dev}"));
        ip(host, &format!("link set {dev} multicast off"));
        ip(host, &format!("link set {dev} up"));
    }
    let on = |host: &hetpatrol_radio::Host, peer: [u8; 4]| {
        host.run_in(move || {
            if static_peers {
                rendezvous::ensure(PEERS, vec![Ipv4Addr::from(peer)]);
            }
            // SUBNET: every interface, as ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET gives.
            DomainParticipantBuilder::new(PEERS)
                .build()
                .expect("a participant")
        })
        .expect("inside the host")
    };
    let writer_side = on(&a, [10, 77, 0, 2]);
    let reader_side = on(&b, [10, 77, 0, 1]);
    let _writer = probe_writer(&writer_side);
    Some(sees_probe_writer(&reader_side, within))
}

#[test]
fn static_peers_meet_across_a_link_without_multicast_and_only_as_static_peers() {
    let t0 = Instant::now();
    let Some(met) = across_a_link(true, Duration::from_secs(25)) else {
        return;
    };
    assert!(met, "static peers never met");
    eprintln!("static peers met after {:.1} s", t0.elapsed().as_secs_f64());
    let Some(met) = across_a_link(false, Duration::from_secs(12)) else {
        return;
    };
    assert!(
        !met,
        "the hosts met without static peers: multicast on the link?"
    );
}
