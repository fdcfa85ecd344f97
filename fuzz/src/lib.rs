//! What every target shares: the embedded default lake, loaded once, and the edge over it.
use std::sync::OnceLock;

use hetpatrol_grid::{LoadedMap, MapSource};
use hetpatrol_shell::edge::{Edge, Inbound};

/// The lake every node runs on by default.
pub fn lake() -> &'static LoadedMap {
    static LAKE: OnceLock<LoadedMap> = OnceLock::new();
    LAKE.get_or_init(|| MapSource::embedded().load().expect("the embedded lake loads"))
}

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
