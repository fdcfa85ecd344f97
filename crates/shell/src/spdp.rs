//! The few bytes of RTPS that [`crate::rendezvous`] reads and writes: who a participant
//! announcement (SPDP) comes from and where that participant listens, and the rendezvous'
//! own announcement.
//!
//! Pure functions over datagrams (RTPS 2.5 §8.3 and §9.4–9.6), with no sockets. Only the
//! fields the rendezvous needs are read; everything else in a datagram is passed on as it
//! came, so a peer reads a forwarded announcement exactly as its sender wrote it.
use std::net::{Ipv4Addr, SocketAddrV4};
use std::time::Duration;

/// A DDS participant's GUID prefix (RTPS 2.5 §9.3.1.1).
pub type Prefix = [u8; 12];

/// What a participant announcement says, as far as the rendezvous cares.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Announcement {
    /// The announcing participant.
    pub prefix: Prefix,
    /// Its IPv4 unicast discovery locators (`PID_METATRAFFIC_UNICAST_LOCATOR`).
    pub metatraffic: Vec<SocketAddrV4>,
    /// How long its peers may hear nothing before they forget it (`PID_PARTICIPANT_LEASE_DURATION`,
    /// 100 s when absent, the RTPS default).
    pub lease: Duration,
    /// The participant is leaving (a disposed or unregistered sample, or a key-only one).
    pub leaving: bool,
    /// Its parameter list as sent, to tell a changed announcement from a repeated one.
    pub parameters: Vec<u8>,
}

const HEADER: usize = 20;
const INFO_DST: u8 = 0x0e;
const DATA: u8 = 0x15;
const SPDP_WRITER: [u8; 4] = [0x00, 0x01, 0x00, 0xc2];
const SPDP_READER: [u8; 4] = [0x00, 0x01, 0x00, 0xc7];
const PARTICIPANT_ENTITY: [u8; 4] = [0x00, 0x00, 0x01, 0xc1];

const PID_SENTINEL: u16 = 0x0001;
const PID_LEASE: u16 = 0x0002;
const PID_DOMAIN_ID: u16 = 0x000f;
const PID_PROTOCOL_VERSION: u16 = 0x0015;
const PID_VENDOR_ID: u16 = 0x0016;
const PID_DEFAULT_UNICAST_LOCATOR: u16 = 0x0031;
const PID_METATRAFFIC_UNICAST_LOCATOR: u16 = 0x0032;
const PID_PARTICIPANT_GUID: u16 = 0x0050;
const PID_BUILTIN_ENDPOINT_SET: u16 = 0x0058;
const PID_STATUS_INFO: u16 = 0x0071;
const LOCATOR_KIND_UDPV4: u32 = 1;

/// The vendor id the rendezvous announces itself with: none assigned by the OMG, so no
/// peer applies a vendor's private extensions to it.
const VENDOR: [u8; 2] = [0x01, 0xfe];

/// The submessages of an RTPS datagram: `(id, little endian, body range)`. `None` when the
/// datagram is not RTPS or a submessage runs past its end.
fn submessages(datagram: &[u8]) -> Option<Vec<(u8, bool, std::ops::Range<usize>)>> {
    if datagram.len() < HEADER || &datagram[..4] != b"RTPS" {
        return None;
    }
    let mut out = Vec::new();
    let mut at = HEADER;
    while at + 4 <= datagram.len() {
        let (id, flags) = (datagram[at], datagram[at + 1]);
        let little = flags & 1 == 1;
        let raw = [datagram[at + 2], datagram[at + 3]];
        let len = usize::from(if little {
            u16::from_le_bytes(raw)
        } else {
            u16::from_be_bytes(raw)
        });
        let body = at + 4;
        // RTPS 2.5 §9.4.5.1.3: a zero length on the last submessage means "to the end".
        let end = if len == 0 { datagram.len() } else { body + len };
        if end > datagram.len() {
            return None;
        }
        out.push((id, little, body..end));
        at = end;
    }
    Some(out)
}

fn u16_at(b: &[u8], at: usize, little: bool) -> Option<u16> {
    let raw: [u8; 2] = b.get(at..at + 2)?.try_into().ok()?;
    Some(if little {
        u16::from_le_bytes(raw)
    } else {
        u16::from_be_bytes(raw)
    })
}

fn u32_at(b: &[u8], at: usize, little: bool) -> Option<u32> {
    let raw: [u8; 4] = b.get(at..at + 4)?.try_into().ok()?;
    Some(if little {
        u32::from_le_bytes(raw)
    } else {
        u32::from_be_bytes(raw)
    })
}

/// The parameters of a parameter list up to its sentinel: `(pid, value)`, the pid without
/// its vendor-specific and must-understand bits. `None` when one runs past the end.
fn parameters(list: &[u8], little: bool) -> Option<Vec<(u16, &[u8])>> {
    let mut out = Vec::new();
    let mut at = 0;
    loop {
        let pid = u16_at(list, at, little)? & 0x3fff;
        let len = usize::from(u16_at(list, at + 2, little)?);
        if pid == PID_SENTINEL {
            return Some(out);
        }
        let value = list.get(at + 4..at + 4 + len)?;
        out.push((pid, value));
        at += 4 + len;
    }
}

/// Reads the participant announcement in `datagram`: a DATA submessage of the SPDP writer
/// (RTPS 2.5 §8.5.3). `None` for anything else (other traffic, fragments, a malformed or
/// truncated datagram).
pub fn read(datagram: &[u8]) -> Option<Announcement> {
    for (id, little, body) in submessages(datagram)? {
        if id != DATA {
            continue;
        }
        let b = &datagram[body.clone()];
        let flags = datagram[body.start - 3];
        let (inline_qos, data, key) = (flags & 0x02 != 0, flags & 0x04 != 0, flags & 0x08 != 0);
        if b.get(8..12) != Some(&SPDP_WRITER[..]) {
            continue;
        }
        let mut at = 4 + usize::from(u16_at(b, 2, little)?);
        let mut leaving = key && !data;
        if inline_qos {
            let qos = parameters(b.get(at..)?, little)?;
            if let Some((_, v)) = qos.iter().find(|(pid, _)| *pid == PID_STATUS_INFO) {
                // The status flags are the low bits of its last byte (§9.6.3.9).
                leaving |= v.get(3).is_some_and(|f| f & 0x03 != 0);
            }
            at += qos.iter().map(|(_, v)| 4 + v.len()).sum::<usize>() + 4;
        }
        let payload = b.get(at..)?;
        // The payload's own encapsulation says its byte order: PL_CDR_BE 0x0002, PL_CDR_LE 0x0003.
        let payload_little = match payload.get(..2)? {
            [0x00, 0x03] => true,
            [0x00, 0x02] => false,
            // A key-only (leaving) sample may carry its key, the GUID, as plain CDR.
            [0x00, 0x00 | 0x01] if leaving => {
                return Some(Announcement {
                    prefix: payload.get(4..16)?.try_into().ok()?,
                    metatraffic: Vec::new(),
                    lease: Duration::ZERO,
                    leaving,
                    parameters: Vec::new(),
                })
            }
            _ => return None,
        };
        let list = payload.get(4..)?;
        let params = parameters(list, payload_little)?;
        let mut prefix = None;
        let mut metatraffic = Vec::new();
        let mut lease = Duration::from_secs(100);
        for (pid, v) in &params {
            match *pid {
                PID_PARTICIPANT_GUID => prefix = v.get(..12).and_then(|p| p.try_into().ok()),
                PID_METATRAFFIC_UNICAST_LOCATOR => {
                    let kind = u32_at(v, 0, payload_little)?;
                    let port = u32_at(v, 4, payload_little)?;
                    let addr: [u8; 4] = v.get(20..24)?.try_into().ok()?;
                    if kind == LOCATOR_KIND_UDPV4 {
                        if let Ok(port) = u16::try_from(port) {
                            metatraffic.push(SocketAddrV4::new(Ipv4Addr::from(addr), port));
                        }
                    }
                }
                PID_LEASE => {
                    let secs = u32_at(v, 0, payload_little)?;
                    let fraction = u32_at(v, 4, payload_little)?;
                    lease = Duration::from_secs(u64::from(secs))
                        + Duration::from_secs_f64(f64::from(fraction) / 4_294_967_296.0);
                }
                _ => {}
            }
        }
        return Some(Announcement {
            prefix: prefix?,
            metatraffic,
            lease,
            leaving,
            parameters: list.to_vec(),
        });
    }
    None
}

/// Makes `datagram` addressed to every participant: each INFO_DST submessage's prefix becomes
/// GUIDPREFIX_UNKNOWN (§8.3.7.7), so a peer reads an announcement that was meant for the
/// rendezvous as meant for it too.
pub fn to_everyone(datagram: &mut [u8]) {
    let Some(subs) = submessages(datagram) else {
        return;
    };
    for (id, _, body) in subs {
        if id == INFO_DST && body.len() >= 12 {
            datagram[body.start..body.start + 12].fill(0);
        }
    }
}

fn param(out: &mut Vec<u8>, pid: u16, value: &[u8]) {
    out.extend_from_slice(&pid.to_le_bytes());
    // Parameter values are padded to 4 bytes (§9.4.2.11).
    let padded = value.len().div_ceil(4) * 4;
    out.extend_from_slice(&u16::try_from(padded).unwrap_or(0).to_le_bytes());
    out.extend_from_slice(value);
    out.resize(out.len() + padded - value.len(), 0);
}

fn locator(at: SocketAddrV4) -> [u8; 24] {
    let mut l = [0u8; 24];
    l[..4].copy_from_slice(&LOCATOR_KIND_UDPV4.to_le_bytes());
    l[4..8].copy_from_slice(&u32::from(at.port()).to_le_bytes());
    l[20..].copy_from_slice(&at.ip().octets());
    l
}

/// The rendezvous' own announcement, sample number `sn`: a participant `prefix` in `domain`
/// with only the SPDP endpoints (so peers send it their announcements and nothing else),
/// listening at `at`, forgotten after `lease` without news.
pub fn announcement(
    prefix: &Prefix,
    domain: u16,
    at: SocketAddrV4,
    lease: Duration,
    sn: u32,
) -> Vec<u8> {
    let mut list = Vec::new();
    param(&mut list, PID_PROTOCOL_VERSION, &[2, 5]);
    param(&mut list, PID_VENDOR_ID, &VENDOR);
    let mut guid = prefix.to_vec();
    guid.extend_from_slice(&PARTICIPANT_ENTITY);
    param(&mut list, PID_PARTICIPANT_GUID, &guid);
    param(&mut list, PID_DOMAIN_ID, &u32::from(domain).to_le_bytes());
    param(&mut list, PID_METATRAFFIC_UNICAST_LOCATOR, &locator(at));
    param(&mut list, PID_DEFAULT_UNICAST_LOCATOR, &locator(at));
    let secs = u32::try_from(lease.as_secs()).unwrap_or(u32::MAX);
    let mut d = secs.to_le_bytes().to_vec();
    d.extend_from_slice(&0u32.to_le_bytes());
    param(&mut list, PID_LEASE, &d);
    // DISC_BUILTIN_ENDPOINT_PARTICIPANT_ANNOUNCER | _DETECTOR (§9.3.2): SPDP only, no SEDP.
    param(&mut list, PID_BUILTIN_ENDPOINT_SET, &0x3u32.to_le_bytes());
    list.extend_from_slice(&PID_SENTINEL.to_le_bytes());
    list.extend_from_slice(&[0, 0]);

    let mut data = Vec::new();
    data.extend_from_slice(&[0, 0]); // extra flags
    data.extend_from_slice(&16u16.to_le_bytes()); // octets to inline QoS
    data.extend_from_slice(&SPDP_READER);
    data.extend_from_slice(&SPDP_WRITER);
    data.extend_from_slice(&0i32.to_le_bytes());
    data.extend_from_slice(&sn.to_le_bytes());
    data.extend_from_slice(&[0x00, 0x03, 0x00, 0x00]); // PL_CDR_LE
    data.extend_from_slice(&list);

    let mut out = Vec::with_capacity(HEADER + 4 + data.len());
    out.extend_from_slice(b"RTPS");
    out.extend_from_slice(&[2, 5]);
    out.extend_from_slice(&VENDOR);
    out.extend_from_slice(prefix);
    out.push(DATA);
    out.push(0x01 | 0x04); // little endian, data
    out.extend_from_slice(&u16::try_from(data.len()).unwrap_or(0).to_le_bytes());
    out.extend_from_slice(&data);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An SPDP datagram written out by hand from RTPS 2.5 §9.4 and §9.6 (big-endian
    /// submessage and payload, an INFO_DST first, an inline status, a vendor-specific
    /// parameter), not by [`announcement`].
    fn hand_made(status: u8) -> Vec<u8> {
        let mut d = b"RTPS".to_vec();
        d.extend_from_slice(&[2, 3, 0x01, 0x0f]);
        d.extend_from_slice(&[0xaa; 12]);
        // INFO_DST to some other participant.
        d.extend_from_slice(&[0x0e, 0x00, 0x00, 0x0c]);
        d.extend_from_slice(&[0x77; 12]);
        let mut body = vec![0, 0, 0, 16];
        body.extend_from_slice(&[0x00, 0x01, 0x00, 0xc7, 0x00, 0x01, 0x00, 0xc2]);
        body.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0, 9]);
        // inline QoS: PID_STATUS_INFO, then the sentinel
        body.extend_from_slice(&[0x00, 0x71, 0x00, 0x04, 0, 0, 0, status]);
        body.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        body.extend_from_slice(&[0x00, 0x02, 0x00, 0x00]); // PL_CDR_BE
        body.extend_from_slice(&[0x00, 0x50, 0x00, 0x10]);
        body.extend_from_slice(&[0xaa; 12]);
        body.extend_from_slice(&[0, 0, 1, 0xc1]);
        body.extend_from_slice(&[0x80, 0x07, 0x00, 0x04, 1, 2, 3, 4]); // vendor-specific
        body.extend_from_slice(&[0x00, 0x32, 0x00, 0x18, 0, 0, 0, 1, 0, 0, 0x1d, 0x0c]);
        body.extend_from_slice(&[0; 12]);
        body.extend_from_slice(&[127, 0, 0, 1]);
        body.extend_from_slice(&[0x00, 0x02, 0x00, 0x08, 0, 0, 0, 20, 0x80, 0, 0, 0]);
        body.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
        d.extend_from_slice(&[0x15, 0x06]); // DATA, big endian, inline QoS + data
        d.extend_from_slice(&u16::try_from(body.len()).unwrap().to_be_bytes());
        d.extend_from_slice(&body);
        d
    }

    #[test]
    fn reads_a_hand_made_announcement() {
        let a = read(&hand_made(0)).expect("an announcement");
        assert_eq!(a.prefix, [0xaa; 12]);
        assert_eq!(
            a.metatraffic,
            vec![SocketAddrV4::new(Ipv4Addr::LOCALHOST, 0x1d0c)]
        );
        assert_eq!(a.lease, Duration::from_millis(20_500));
        assert!(!a.leaving);
        assert!(read(&hand_made(1)).expect("a dispose").leaving);
        assert!(read(&hand_made(2)).expect("an unregister").leaving);
    }

    #[test]
    fn refuses_what_is_not_an_announcement() {
        let good = hand_made(0);
        for cut in [0, 10, 19, 30, good.len() - 30, good.len() - 3] {
            assert_eq!(read(&good[..cut]), None, "cut at {cut}");
        }
        let mut other_writer = good.clone();
        // The writer id's last byte (header, INFO_DST, DATA header, 11 bytes into the body):
        // 0xc2 (SPDP) becomes 0x02 (a user writer).
        let at = 20 + 16 + 4 + 11;
        assert_eq!(other_writer[at], 0xc2);
        other_writer[at] = 0x02;
        assert_eq!(read(&other_writer), None);
        let mut not_rtps = good;
        not_rtps[0] = b'X';
        assert_eq!(read(&not_rtps), None);
    }

    #[test]
    fn to_everyone_clears_only_the_destination() {
        let mut d = hand_made(0);
        let before = d.clone();
        to_everyone(&mut d);
        assert_eq!(&d[24..36], &[0; 12]);
        assert_eq!(d[..24], before[..24]);
        assert_eq!(d[36..], before[36..]);
        assert_eq!(read(&d), read(&before));
    }

    #[test]
    fn its_own_announcement_reads_back() {
        let at = SocketAddrV4::new(Ipv4Addr::LOCALHOST, 7409);
        let d = announcement(&[5; 12], 0, at, Duration::from_secs(30), 7);
        let a = read(&d).expect("readable");
        assert_eq!(a.prefix, [5; 12]);
        assert_eq!(a.metatraffic, vec![at]);
        assert_eq!(a.lease, Duration::from_secs(30));
        assert!(!a.leaving);
        // the submessage length covers the rest of the datagram exactly
        assert_eq!(
            usize::from(u16::from_le_bytes([d[22], d[23]])),
            d.len() - 24
        );
    }
}
