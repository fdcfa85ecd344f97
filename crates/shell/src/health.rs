/*!
Whether this process's DDS participants still run.

RustDDS 0.15 runs two threads per participant, its event loop and its discovery, and ends each
of them on any error of its poll, `EINTR` included. Linux returns `EINTR` from `epoll_wait` to
a process that was stopped and then continued (SIGSTOP and SIGCONT, a debugger attaching, a
laptop's suspend; see signal(7)), so such a process wakes with participants that neither hear
nor send, and nothing in RustDDS says so. A node loop checks here about once a second
([`check`]) and stops with [`Error::ParticipantLost`] instead of running deaf: whatever
supervises it (`hetpatrol launch --processes --respawn`, systemd, launch_ros's `respawn`)
starts it again with a fresh participant.

The check counts the threads by the names RustDDS gives them, as Linux shows them in
`/proc/self/task/<tid>/comm`, against the participants this process's nodes hold. A participant
made by other code only adds threads, so it can hide a loss but never fake one. Where there is
no `/proc`, nothing is checked.
*/
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::Error;

/// The participants held by this process's [`crate::RosNode`]s.
static HELD: AtomicUsize = AtomicUsize::new(0);

/// The process's last check, shared by every node loop in it.
static LAST: Mutex<Last> = Mutex::new(Last {
    at: None,
    verdict: Ok(()),
    suspect: false,
});

/// The process's last check and what it concluded.
struct Last {
    at: Option<Instant>,
    verdict: Result<(), Lost>,
    /// The check before found a thread missing. A thread takes its name only once it runs,
    /// a moment after its participant was made, so one short count is not yet a loss: two in
    /// a row, a second apart, are.
    suspect: bool,
}

/// How long one check stands for all the node loops of a process.
const CHECK_EVERY: Duration = Duration::from_secs(1);

/// The names RustDDS gives its threads, as Linux keeps them (the first 15 bytes).
const EVENT_LOOP: &str = "RustDDS Partici";
const DISCOVERY: &str = "RustDDS discove";

/// Counts one participant for as long as it lives. Held by a [`crate::RosNode`] as its first
/// field, so the count falls before the participant's threads end, and rises only after they
/// started: a participant coming or going never looks lost.
#[derive(Debug)]
pub(crate) struct Held(());

impl Held {
    pub(crate) fn new() -> Held {
        HELD.fetch_add(1, Ordering::SeqCst);
        Held(())
    }
}

impl Drop for Held {
    fn drop(&mut self) {
        HELD.fetch_sub(1, Ordering::SeqCst);
    }
}

/// The running RustDDS threads of the process.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Threads {
    /// Participant event loops (they send and receive).
    pub event_loops: usize,
    /// Discovery threads (they find peers and keep this participant alive at theirs).
    pub discovery: usize,
}

/// Which of a participant's threads are gone, and how many.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lost {
    /// Participants the process's nodes hold.
    pub held: usize,
    /// The threads still running.
    pub running: Threads,
}

impl std::fmt::Display for Lost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} DDS participant(s) but {} event loop(s) and {} discovery thread(s) still run; \
             RustDDS ends them when the process is stopped and continued (SIGSTOP/SIGCONT, a \
             debugger, a suspend), so this node can neither hear nor be heard and stops for its \
             supervisor to restart it",
            self.held, self.running.event_loops, self.running.discovery
        )
    }
}

/// Judges `running` threads against `held` participants: each needs both of its threads.
pub fn judge(held: usize, running: Threads) -> Result<(), Lost> {
    if running.event_loops < held || running.discovery < held {
        Err(Lost { held, running })
    } else {
        Ok(())
    }
}

/// Counts the RustDDS threads in `comms`, one thread name per item (as `comm` holds it,
/// newline and all).
pub fn count<'a>(comms: impl IntoIterator<Item = &'a str>) -> Threads {
    let mut t = Threads {
        event_loops: 0,
        discovery: 0,
    };
    for c in comms {
        match c.trim_end() {
            EVENT_LOOP => t.event_loops += 1,
            DISCOVERY => t.discovery += 1,
            _ => {}
        }
    }
    t
}

/// The RustDDS threads now running in this process, or `None` without `/proc`.
pub fn running() -> Option<Threads> {
    let tasks = std::fs::read_dir("/proc/self/task").ok()?;
    // A thread that ends between the listing and the read is simply not counted.
    let comms: Vec<String> = tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("comm")).ok())
        .collect();
    Some(count(comms.iter().map(String::as_str)))
}

/// Whether the participants of this process's nodes still run (checked at most once a second
/// per process; callers in between get that answer). A loss is reported once two checks in a
/// row find it, so within about two seconds.
///
/// # Errors
/// [`Error::ParticipantLost`] once a participant's thread has ended.
pub fn check() -> Result<(), Error> {
    let mut last = match LAST.lock() {
        Ok(l) => l,
        Err(p) => p.into_inner(),
    };
    if last.at.is_none_or(|at| at.elapsed() >= CHECK_EVERY) {
        let held = HELD.load(Ordering::SeqCst);
        let now = match running() {
            Some(running) if held > 0 => judge(held, running),
            _ => Ok(()),
        };
        last.verdict = match now {
            Err(lost) if !last.suspect => {
                last.suspect = true;
                tracing::debug!("a participant's thread looks missing: {lost}");
                Ok(())
            }
            now => {
                last.suspect = now.is_err();
                now
            }
        };
        last.at = Some(Instant::now());
    }
    let verdict = last.verdict;
    verdict.map_err(|lost| Error::ParticipantLost(lost.to_string()))
}

/// One loop's view of [`check`]: asks the process at most once a [`CHECK_EVERY`], so a loop
/// that runs on every message takes no lock on the way.
#[derive(Debug)]
pub struct Watch {
    next: Instant,
}

impl Default for Watch {
    fn default() -> Self {
        Watch::new()
    }
}

impl Watch {
    /// A watch whose first check is due at once.
    pub fn new() -> Watch {
        Watch {
            next: Instant::now(),
        }
    }

    /// [`check`], when one is due.
    ///
    /// # Errors
    /// [`Error::ParticipantLost`], as [`check`].
    pub fn check(&mut self) -> Result<(), Error> {
        let now = Instant::now();
        if now < self.next {
            return Ok(());
        }
        self.next = now + CHECK_EVERY;
        check()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn threads(event_loops: usize, discovery: usize) -> Threads {
        Threads {
            event_loops,
            discovery,
        }
    }

    #[test]
    fn linux_thread_names_are_counted_by_kind() {
        // RustDDS names them "RustDDS Participant 3 event loop" and "RustDDS discovery thread";
        // Linux keeps 15 bytes and `comm` ends in a newline.
        let comms = [
            "hetpatrol\n",
            "RustDDS Partici\n",
            "RustDDS discove\n",
            "RustDDS Partici\n",
            "RustDDS discove\n",
            "smol-0\n",
            "RustDDS\n",
        ];
        assert_eq!(count(comms), threads(2, 2));
    }

    #[test]
    fn every_participant_needs_both_of_its_threads() {
        assert_eq!(judge(0, threads(0, 0)), Ok(()));
        assert_eq!(judge(9, threads(9, 9)), Ok(()));
        // Another participant of the process (a test's own, say) only adds threads.
        assert_eq!(judge(2, threads(3, 3)), Ok(()));
        // After SIGSTOP/SIGCONT in a 9-node launch: 4 event loops and no discovery left.
        assert_eq!(
            judge(9, threads(4, 0)),
            Err(Lost {
                held: 9,
                running: threads(4, 0)
            })
        );
        assert!(judge(1, threads(1, 0)).is_err());
        assert!(judge(1, threads(0, 1)).is_err());
    }
}
