/*!
The loop every node shell runs: its subscriptions merged into one stream, a timer, and the
shutdown flag.

A shell lists its subscriptions with [`Inputs::add`], each mapped to the shell's own input
enum, then calls [`Inputs::run`] with one closure that gets every [`Incoming`] item (a message,
a message that did not decode, or a tick of the timer) and says when to wake it next. The
closure converts, calls the core's handler and publishes; nothing else happens in a shell.
*/
use std::ops::ControlFlow;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures::stream::{select_all, LocalBoxStream, StreamExt};
use hetpatrol_protocol::{Origin, Stamp};
use serde::de::DeserializeOwned;

use crate::{Error, In, Services, Shutdown};

/// One item of a node's input.
#[derive(Debug)]
pub enum Incoming<I> {
    /// A message, mapped to the shell's input type.
    Msg(I),
    /// A message on `topic` that did not decode.
    Undecodable {
        /// The topic.
        topic: String,
        /// Why.
        error: String,
    },
    /// The timer fired.
    Tick,
}

/// A node's subscriptions, merged, and its parameter services and diagnostics.
pub struct Inputs<'a, I> {
    streams: Vec<LocalBoxStream<'a, Incoming<I>>>,
    services: Option<Services<I>>,
}

impl<I> Default for Inputs<'_, I> {
    fn default() -> Self {
        Inputs {
            streams: Vec::new(),
            services: None,
        }
    }
}

impl<'a, I: 'a> Inputs<'a, I> {
    /// No inputs yet.
    pub fn new() -> Self {
        Inputs::default()
    }

    /// Adds a subscription, each message mapped by `f` (and counted for the diagnostics).
    pub fn add<T: DeserializeOwned + 'static>(&mut self, sub: &'a In<T>, f: impl Fn(T) -> I + 'a) {
        self.add_with_origin(sub, move |m, _| f(m));
    }

    /// Adds a subscription, each message mapped by `f` with where it came from (for a node
    /// that watches its streams for gaps: [`hetpatrol_protocol::StreamWatch`]).
    pub fn add_with_origin<T: DeserializeOwned + 'static>(
        &mut self,
        sub: &'a In<T>,
        f: impl Fn(T, Origin) -> I + 'a,
    ) {
        let topic = sub.topic().to_owned();
        let taken = sub.counter().clone();
        let stall_after = sub.stall_after();
        if let Some(n) = stall_after {
            tracing::warn!(
                topic,
                "fault injected: the subscription stalls after {n} messages"
            );
        }
        let mut passed = 0u64;
        self.streams.push(
            sub.inner()
                .async_stream()
                .map(move |r| match r {
                    Ok(_) if stall_after.is_some_and(|n| passed >= n) => Incoming::Tick,
                    Ok((m, info)) => {
                        passed += 1;
                        taken.bump();
                        Incoming::Msg(f(m, crate::origin(&info)))
                    }
                    Err(e) => Incoming::Undecodable {
                        topic: topic.clone(),
                        error: e.to_string(),
                    },
                })
                .boxed_local(),
        );
    }

    /// Answers the node's parameter services and sends its diagnostics between inputs; an
    /// accepted parameter set reaches the loop's closure as an [`Incoming::Msg`].
    pub fn serve(mut self, services: Services<I>) -> Self {
        self.services = Some(services);
        self
    }

    /// Runs until `on` breaks or `shutdown` is requested: every input goes to `on`, which
    /// returns how long to sleep at most before the next [`Incoming::Tick`].
    ///
    /// # Errors
    /// [`Error::ParticipantLost`] when the process's DDS threads have stopped
    /// ([`crate::health`]): the loop would otherwise wait for ever on inputs that cannot come.
    pub fn run(
        self,
        shutdown: &Shutdown,
        mut on: impl FnMut(Incoming<I>) -> ControlFlow<(), Duration>,
    ) -> Result<(), Error> {
        let mut services = self.services;
        let mut merged = select_all(self.streams);
        let mut applied = Vec::new();
        let mut wait = Duration::from_millis(10);
        let mut health = crate::health::Watch::new();
        smol::block_on(async {
            loop {
                if shutdown.requested() {
                    return Ok(());
                }
                health.check()?;
                let tick = wait.min(Duration::from_millis(50));
                let next = smol::future::or(async { merged.next().await }, async {
                    smol::Timer::after(tick).await;
                    Some(Incoming::Tick)
                })
                .await;
                let item = next.unwrap_or(Incoming::Tick);
                if let Some(s) = services.as_mut() {
                    s.serve(&mut applied);
                    for set in applied.drain(..) {
                        if let ControlFlow::Break(()) = on(Incoming::Msg(set)) {
                            return Ok(());
                        }
                    }
                }
                match on(item) {
                    ControlFlow::Break(()) => return Ok(()),
                    ControlFlow::Continue(w) => wait = w,
                }
            }
        })
    }
}

/// Time since a node started, and the wall clock as stamps.
#[derive(Clone, Copy, Debug)]
pub struct WallClock {
    start: Instant,
    epoch: Stamp,
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock::new()
    }
}

impl WallClock {
    /// Starts now.
    pub fn new() -> WallClock {
        WallClock {
            start: Instant::now(),
            epoch: wall_stamp(),
        }
    }

    /// Seconds since the start.
    pub fn secs(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The wall-clock stamp of the start.
    pub fn epoch(&self) -> Stamp {
        self.epoch
    }

    /// The wall-clock stamp now.
    pub fn now(&self) -> Stamp {
        Stamp::from_nanos(
            self.epoch
                .nanos()
                .saturating_add(self.start.elapsed().as_nanos() as i64),
        )
    }
}

/// The wall clock as a stamp (Unix epoch).
pub fn wall_stamp() -> Stamp {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    Stamp::from_nanos(i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}
