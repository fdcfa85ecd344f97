//! `/rosout`: what a node logs through `tracing` also goes out as `rcl_interfaces/Log`, so
//! `ros2 topic echo /rosout`, rqt_console and bag recorders see rejection reasons and
//! warnings, not only stderr.
//!
//! Every node runs on a thread of its own (one per node in `hetpatrol launch`, the main
//! thread of a node binary). [`RosNode`](crate::RosNode) registers its ROS logger for its
//! thread while it lives; [`RosoutLayer`], installed by [`init_logging`](crate::init_logging),
//! sends the events of that thread which the log filter lets through to that node's
//! `/rosout` writer. Events of other threads (the DDS stack's) stay on stderr.
use std::cell::{Cell, RefCell};
use std::fmt::Write as _;

use ros2_client::builtin_interfaces::Time;
use ros2_client::log::Log;
use ros2_client::{NodeLoggingHandle, RosoutRaw};
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::Context;
use tracing_subscriber::Layer;

/// A node's ROS logger: its writer and its logger name (`ns.node`, as rcl names it).
struct Logger {
    handle: NodeLoggingHandle,
    name: String,
}

thread_local! {
    static LOGGER: RefCell<Option<Logger>> = const { RefCell::new(None) };
    /// Set while publishing, so that anything the DDS stack logs meanwhile is not sent again.
    static SENDING: Cell<bool> = const { Cell::new(false) };
}

/// The rcl logger name of `name` in `namespace`: `asv_0.asv` for `/asv_0/asv`.
pub fn logger_name(namespace: &str, name: &str) -> String {
    let ns = namespace.trim_matches('/').replace('/', ".");
    if ns.is_empty() {
        name.to_owned()
    } else {
        format!("{ns}.{name}")
    }
}

/// While it lives, this thread's events go to the node's `/rosout` writer.
#[must_use = "the node logs to /rosout only while the registration lives"]
pub struct Registration(());

impl Drop for Registration {
    fn drop(&mut self) {
        LOGGER.with(|l| l.borrow_mut().take());
    }
}

/// Sends this thread's events to `handle` as logger `name` until the registration drops.
pub(crate) fn register(handle: NodeLoggingHandle, name: String) -> Registration {
    LOGGER.with(|l| *l.borrow_mut() = Some(Logger { handle, name }));
    Registration(())
}

/// The `tracing` layer that forwards node threads' events to `/rosout`.
#[derive(Clone, Copy, Debug, Default)]
pub struct RosoutLayer;

/// The event's message, then its other fields as `key=value`.
#[derive(Default)]
struct Text {
    message: String,
    fields: String,
}

impl Visit for Text {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            let _ = write!(self.fields, " {}={value:?}", field.name());
        }
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            let _ = write!(self.fields, " {}={value}", field.name());
        }
    }
}

fn severity(level: &Level) -> u8 {
    match *level {
        Level::ERROR => Log::ERROR,
        Level::WARN => Log::WARN,
        Level::INFO => Log::INFO,
        _ => Log::DEBUG,
    }
}

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        if SENDING.with(Cell::get) {
            return;
        }
        LOGGER.with(|l| {
            let Ok(logger) = l.try_borrow() else {
                return;
            };
            let Some(logger) = logger.as_ref() else {
                return;
            };
            let writer = logger.handle.rosout_writer();
            let Some(writer) = writer.as_ref() else {
                return;
            };
            let meta = event.metadata();
            let mut text = Text::default();
            event.record(&mut text);
            text.message.push_str(&text.fields);
            SENDING.with(|s| s.set(true));
            // A log line that cannot be sent is still on stderr; reporting the failure here
            // would only log again.
            let _ = writer.publish(Log {
                stamp: Time::now(),
                level: severity(meta.level()),
                name: logger.name.clone(),
                msg: text.message,
                file: meta.file().unwrap_or_default().to_owned(),
                function: meta.target().to_owned(),
                line: meta.line().unwrap_or(0),
            });
            SENDING.with(|s| s.set(false));
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logger_names_follow_rcl() {
        assert_eq!(logger_name("/asv_0", "asv"), "asv_0.asv");
        assert_eq!(logger_name("/", "world_sim"), "world_sim");
        assert_eq!(logger_name("/fleet/a", "x"), "fleet.a.x");
    }
}
