//! What the discovery rendezvous costs (figures, not tests): time per call of its core, and
//! the datagrams it sends, for fleets of 10 and 60 participants and with a static peer host.
//!
//! ```text
//! cargo run --release --example rendezvous_bench
//! ```
//!
//! The participants' announcements are made by the rendezvous' own writer (236 bytes, as
//! RustDDS's are). Each participant announces itself every 10 s, as RustDDS does; the
//! rendezvous ticks every second. Ten minutes of that are played on a virtual clock, after
//! everyone has joined, and the sends counted. Call times are p50 / p99 over every call.
use std::collections::BTreeSet;
use std::net::{Ipv4Addr, SocketAddrV4};
use std::time::{Duration, Instant};

use hetpatrol_shell::rendezvous::{port, slot_port, Rendezvous};
use hetpatrol_shell::spdp;

const DOMAIN: u16 = 0;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn case(participants: u16, static_peers: Vec<Ipv4Addr>) {
    let label = format!(
        "{participants} participants{}",
        if static_peers.is_empty() {
            String::new()
        } else {
            format!(", {} static peer host", static_peers.len())
        }
    );
    let at = SocketAddrV4::new(Ipv4Addr::LOCALHOST, port(DOMAIN));
    let mut r = Rendezvous::new([9; 12], DOMAIN, at, static_peers);
    let announcements: Vec<Vec<u8>> = (0..participants)
        .map(|k| {
            let mut prefix = [0u8; 12];
            prefix[..2].copy_from_slice(&k.to_le_bytes());
            let at = SocketAddrV4::new(Ipv4Addr::LOCALHOST, slot_port(DOMAIN, k).unwrap_or(0));
            spdp::announcement(&prefix, DOMAIN, at, Duration::from_secs(50), 1)
        })
        .collect();
    let bound: BTreeSet<u16> = (0..participants)
        .filter_map(|k| slot_port(DOMAIN, k))
        .collect();
    let t0 = Instant::now();
    let mut joins = 0;
    for a in &announcements {
        joins += r.heard(t0, Ipv4Addr::LOCALHOST, a).len();
    }
    let (mut heard_us, mut tick_us, mut sent, mut bytes) = (Vec::new(), Vec::new(), 0, 0);
    let minutes = 10;
    for second in 1..=minutes * 60 {
        let now = t0 + Duration::from_secs(second);
        let t = Instant::now();
        let sends = r.tick(now, Some(&bound));
        tick_us.push(t.elapsed().as_secs_f64() * 1e6);
        sent += sends.len();
        bytes += sends.iter().map(|(_, d)| d.len()).sum::<usize>();
        // Each participant's periodic announcement, spread over the 10 s.
        for (k, a) in announcements.iter().enumerate() {
            if (second + k as u64) % 10 == 0 {
                let t = Instant::now();
                let sends = r.heard(now, Ipv4Addr::LOCALHOST, a);
                heard_us.push(t.elapsed().as_secs_f64() * 1e6);
                sent += sends.len();
                bytes += sends.iter().map(|(_, d)| d.len()).sum::<usize>();
            }
        }
    }
    heard_us.sort_by(f64::total_cmp);
    tick_us.sort_by(f64::total_cmp);
    let secs = (minutes * 60) as f64;
    println!(
        "| {label} | {joins} | {:.0} /s | {:.1} kB/s | {:.1} / {:.1} µs | {:.1} / {:.1} µs |",
        sent as f64 / secs,
        bytes as f64 / secs / 1000.0,
        percentile(&heard_us, 0.5),
        percentile(&heard_us, 0.99),
        percentile(&tick_us, 0.5),
        percentile(&tick_us, 0.99),
    );
}

fn main() {
    println!(
        "| case | sends as they joined | sends, steady | bytes, steady | heard p50 / p99 | tick p50 / p99 |"
    );
    println!("|---|---|---|---|---|---|");
    case(10, Vec::new());
    case(60, Vec::new());
    case(10, vec![Ipv4Addr::new(10, 0, 0, 2)]);
}
