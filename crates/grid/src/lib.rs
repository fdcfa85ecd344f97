//! Lake grids and the geometry every hetpatrol node shares.
//!
//! # Brief overview
//!
//! * [`GridMap`] is the navigation grid: `true` = water, `false` = land or outside the lake,
//!   stored row-major with `(row, col)` cells. It keeps the list of water cells in row-major
//!   order (the order planners sample from) and, where known, its [`Georeference`].
//! * [`Cell`] and [`Heading`] are the 8-connected grid positions and moves of the ASVs.
//! * [`Disk`] and [`Square`] are the sensing footprints: the ASV influence disk and the drone
//!   camera square, clipped to the grid on use.
//! * [`Patch`] is a square block of values with validity flags: a raw drone capture or a
//!   filtered snapshot; [`NoiseFilter`] is what a camera's noise does to it.
//! * Loaders: [`GridMap::from_text`] reads the whitespace-separated 0/1 format,
//!   [`GridMap::from_geojson`] rasterises a WGS-84 polygon, and [`default_lake`] gives the
//!   embedded Lake Ypacaraí used when no map is given; [`MapSource`] is the one loader every
//!   node uses (file or embedded lake, cell size, georeference).
//!
//! ```
//! use hetpatrol_grid::{Cell, GridMap};
//! let map = GridMap::from_text("0 0 0\n0 1 1\n0 1 0\n")?;
//! assert_eq!(map.water_count(), 3);
//! assert!(map.is_water(Cell::new(1, 2)));
//! # Ok::<(), hetpatrol_grid::Error>(())
//! ```
#![warn(missing_docs)]

mod cell;
mod embedded;
mod error;
mod footprint;
mod geo;
mod geojson;
mod map;
mod noise;
mod patch;
mod score;
mod seed;
mod source;
mod text;
pub mod uint8;
mod visited;

pub use cell::{Cell, Heading};
pub use embedded::{default_lake, DEFAULT_LAKE_CELL_SIZE_M, DEFAULT_LAKE_GEOJSON};
pub use error::Error;
pub use footprint::{Disk, Square};
pub use geo::{Enu, Georeference, LatLon};
pub use map::GridMap;
pub use noise::{NoiseFilter, NoiseKind, UnknownFilter};
pub use patch::{fisheye_sharp_centre, Patch, Sample};
pub use score::{score, Scores};
pub use seed::stream_seed;
pub use source::{LoadedMap, MapSource};
pub use visited::VisitedMask;

/// A per-cell scalar field over a grid (ground truth, idleness, importance), row-major.
pub type Field = ndarray::Array2<f32>;
