//! What the targets share: the edge over the embedded default lake, for the message-type
//! targets, and the node handlers' drivers ([`handlers`]), for the handler targets.
use hetpatrol_shell::edge::{Edge, Inbound};

pub mod handlers;

pub use handlers::lake;

/// The edge over [`lake`].
pub fn edge_of_lake() -> Edge<'static> {
    let l = lake();
    Edge {
        map: &l.map,
        georef: &l.georef,
    }
}

/// One input of an edge target: the payload through the decode and conversion of `kind`.
/// A panic anywhere below is the failure libFuzzer looks for.
pub fn edge(kind: Inbound, payload: &[u8]) {
    let _ = edge_of_lake().intake(kind, payload);
}
