//! Hosts: private network namespaces with only a loopback, made and entered from Rust.
//!
//! A namespace is made by one short-lived thread (`unshare` changes only the calling thread)
//! and kept alive by a file handle on it, so no process has to sit in it. Sockets stay in the
//! namespace they were made in, whichever thread uses them later; a child process enters a
//! host with [`enter`] before it makes any socket.
use std::fs::File;
use std::os::fd::{AsFd, AsRawFd};
use std::path::{Path, PathBuf};

use nix::sched::{setns, unshare, CloneFlags};
use nix::sys::socket::{
    bind, recv, sendto, socket, AddressFamily, MsgFlags, NetlinkAddr, SockFlag, SockProtocol,
    SockType,
};

use crate::Error;

/// A private network namespace with only its own loopback, up.
#[derive(Debug)]
pub struct Host {
    name: String,
    ns: File,
}

impl Host {
    /// A new host called `name` (for messages only).
    ///
    /// # Errors
    /// [`Error::Namespace`] without `CAP_SYS_ADMIN`, or when its loopback cannot be brought up.
    pub fn new(name: &str) -> Result<Host, Error> {
        let made = std::thread::Builder::new()
            .name(format!("host {name}"))
            .spawn(|| -> Result<File, Error> {
                unshare(CloneFlags::CLONE_NEWNET).map_err(|e| {
                    Error::Namespace(format!(
                        "unshare: {e} (a private network needs CAP_SYS_ADMIN: run as root)"
                    ))
                })?;
                loopback_up()?;
                File::open("/proc/thread-self/ns/net")
                    .map_err(|e| Error::Namespace(format!("/proc/thread-self/ns/net: {e}")))
            })
            .map_err(|e| Error::Namespace(format!("starting a thread: {e}")))?
            .join()
            .map_err(|_| Error::Namespace("the namespace thread panicked".into()))??;
        Ok(Host {
            name: name.to_owned(),
            ns: made,
        })
    }

    /// Its name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// A path another process opens to [`enter`] it, valid while this `Host` lives.
    pub fn path(&self) -> PathBuf {
        PathBuf::from(format!(
            "/proc/{}/fd/{}",
            std::process::id(),
            self.ns.as_raw_fd()
        ))
    }

    /// Runs `f` on a thread inside the host; what it makes (sockets) stays there.
    ///
    /// # Errors
    /// [`Error::Namespace`] when the thread cannot enter.
    pub fn run_in<R: Send, F: FnOnce() -> R + Send>(&self, f: F) -> Result<R, Error> {
        std::thread::scope(|s| {
            s.spawn(|| {
                setns(self.ns.as_fd(), CloneFlags::CLONE_NEWNET)
                    .map_err(|e| Error::Namespace(format!("entering {}: {e}", self.name)))?;
                Ok(f())
            })
            .join()
            .map_err(|_| Error::Namespace(format!("a thread in {} panicked", self.name)))?
        })
    }
}

/// Moves the calling thread into the host at `path` (from [`Host::path`]). A process calls
/// it first, on its main thread, so that every thread it starts later is inside too.
///
/// # Errors
/// [`Error::Namespace`] when `path` is no network namespace or cannot be entered.
pub fn enter(path: &Path) -> Result<(), Error> {
    let f = File::open(path).map_err(|e| Error::Namespace(format!("{}: {e}", path.display())))?;
    setns(f.as_fd(), CloneFlags::CLONE_NEWNET)
        .map_err(|e| Error::Namespace(format!("entering {}: {e}", path.display())))
}

/// Brings `lo` up in the calling thread's namespace: one rtnetlink `RTM_NEWLINK` request,
/// built by hand (a fresh namespace's `lo` is interface 1 and starts down).
fn loopback_up() -> Result<(), Error> {
    const RTM_NEWLINK: u16 = 16;
    const NLM_F_REQUEST: u16 = 1;
    const NLM_F_ACK: u16 = 4;
    const NLMSG_ERROR: u16 = 2;
    const IFF_UP: u32 = 1;
    const LO_INDEX: i32 = 1;
    let err = |what: &str, e: nix::Error| Error::Namespace(format!("bringing lo up: {what}: {e}"));
    let fd = socket(
        AddressFamily::Netlink,
        SockType::Raw,
        SockFlag::SOCK_CLOEXEC,
        SockProtocol::NetlinkRoute,
    )
    .map_err(|e| err("socket", e))?;
    bind(fd.as_raw_fd(), &NetlinkAddr::new(0, 0)).map_err(|e| err("bind", e))?;
    let mut msg = Vec::with_capacity(32);
    // struct nlmsghdr
    msg.extend_from_slice(&32u32.to_ne_bytes());
    msg.extend_from_slice(&RTM_NEWLINK.to_ne_bytes());
    msg.extend_from_slice(&(NLM_F_REQUEST | NLM_F_ACK).to_ne_bytes());
    msg.extend_from_slice(&1u32.to_ne_bytes()); // sequence
    msg.extend_from_slice(&0u32.to_ne_bytes()); // port id: the kernel fills it in
                                                // struct ifinfomsg
    msg.extend_from_slice(&[0u8, 0u8]); // AF_UNSPEC, padding
    msg.extend_from_slice(&0u16.to_ne_bytes()); // device type
    msg.extend_from_slice(&LO_INDEX.to_ne_bytes());
    msg.extend_from_slice(&IFF_UP.to_ne_bytes()); // flags
    msg.extend_from_slice(&IFF_UP.to_ne_bytes()); // change mask
    sendto(
        fd.as_raw_fd(),
        &msg,
        &NetlinkAddr::new(0, 0),
        MsgFlags::empty(),
    )
    .map_err(|e| err("send", e))?;
    let mut buf = [0u8; 256];
    let n = recv(fd.as_raw_fd(), &mut buf, MsgFlags::empty()).map_err(|e| err("recv", e))?;
    if n < 20 || u16::from_ne_bytes([buf[4], buf[5]]) != NLMSG_ERROR {
        return Err(Error::Namespace(
            "bringing lo up: no acknowledgement from the kernel".into(),
        ));
    }
    let code = i32::from_ne_bytes([buf[16], buf[17], buf[18], buf[19]]);
    if code != 0 {
        return Err(err(
            "the kernel refused",
            nix::Error::from_raw(code.saturating_neg()),
        ));
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::net::UdpSocket;

    /// Hosts need root; elsewhere the test says why it did nothing.
    fn host(name: &str) -> Option<Host> {
        match Host::new(name) {
            Ok(h) => Some(h),
            Err(e) => {
                eprintln!("skipped: {e}");
                None
            }
        }
    }

    #[test]
    fn a_host_has_its_own_loopback_up() {
        let Some(a) = host("a") else { return };
        let b = host("b").unwrap();
        // The same port on each host's loopback: two different sockets.
        let sa = a
            .run_in(|| UdpSocket::bind("127.0.0.1:39501"))
            .unwrap()
            .unwrap();
        let sb = b
            .run_in(|| UdpSocket::bind("127.0.0.1:39501"))
            .unwrap()
            .unwrap();
        // Each host's loopback carries its own traffic and nothing of the other's.
        let tx = a
            .run_in(|| UdpSocket::bind("127.0.0.1:0"))
            .unwrap()
            .unwrap();
        tx.send_to(b"on a", "127.0.0.1:39501").unwrap();
        let mut buf = [0u8; 16];
        let n = sa.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"on a");
        sb.set_nonblocking(true).unwrap();
        assert!(sb.recv(&mut buf).is_err(), "b heard a's loopback");
    }

    #[test]
    fn a_process_enters_a_host_by_its_path() {
        let Some(a) = host("a") else { return };
        let sa = a
            .run_in(|| UdpSocket::bind("127.0.0.1:39502"))
            .unwrap()
            .unwrap();
        let path = a.path();
        // What a child does first: enter, then make sockets.
        std::thread::spawn(move || {
            enter(&path).unwrap();
            let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
            tx.send_to(b"hi", "127.0.0.1:39502").unwrap();
        })
        .join()
        .unwrap();
        let mut buf = [0u8; 4];
        let n = sa.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"hi");
        assert!(enter(Path::new("/nonexistent")).is_err());
    }
}
