//! The one map loader every node and command uses: `world_sim`'s `map_file` and
//! `cell_size_m`.
//!
//! * An empty file is the embedded Lake Ypacaraí ([`crate::DEFAULT_LAKE_GEOJSON`]),
//!   rasterised at `cell_size_m` (the cached [`crate::default_lake`] at its own 170 m).
//! * A GeoJSON file is rasterised at `cell_size_m` and keeps its georeference.
//! * A 0/1 text grid has cells of `cell_size_m` metres and no known position: its
//!   georeference puts the south-west corner at 0°, 0° ([`Georeference::unreferenced`]), so
//!   metres and cells are right and latitudes and longitudes are placeholders.
use std::path::Path;
use std::sync::Arc;

use crate::{
    default_lake, Error, Georeference, GridMap, DEFAULT_LAKE_CELL_SIZE_M, DEFAULT_LAKE_GEOJSON,
};

/// A map file and the cell size to read it at.
#[derive(Clone, Debug, PartialEq)]
pub struct MapSource {
    /// Path of a 0/1 text grid or a GeoJSON polygon; empty = the embedded lake.
    pub file: String,
    /// Cell side in metres.
    pub cell_size_m: f64,
}

/// A loaded map with its georeference and a name for logs.
#[derive(Clone, Debug)]
pub struct LoadedMap {
    /// The grid.
    pub map: Arc<GridMap>,
    /// Where it lies (placeholder position for a text grid).
    pub georef: Georeference,
    /// `embedded Lake Ypacaraí` or the file name.
    pub description: String,
}

impl LoadedMap {
    /// A map made in memory (a generated lake), with its georeference or an unreferenced one
    /// of `cell_size_m`.
    ///
    /// # Errors
    /// A cell size or shape no georeference accepts.
    pub fn from_map(
        map: Arc<GridMap>,
        cell_size_m: f64,
        description: &str,
    ) -> Result<LoadedMap, Error> {
        let georef = match map.georeference() {
            Some(g) => g.clone(),
            None => Georeference::unreferenced(cell_size_m, map.rows(), map.cols())?,
        };
        Ok(LoadedMap {
            map,
            georef,
            description: description.to_owned(),
        })
    }
}

impl MapSource {
    /// The embedded lake at its own cell size.
    pub fn embedded() -> MapSource {
        MapSource {
            file: String::new(),
            cell_size_m: DEFAULT_LAKE_CELL_SIZE_M,
        }
    }

    /// Loads the map.
    ///
    /// # Errors
    /// An unreadable or malformed file (naming it), or a cell size no grid accepts.
    pub fn load(&self) -> Result<LoadedMap, Error> {
        let (map, description) = if self.file.is_empty() {
            let map = if self.cell_size_m == DEFAULT_LAKE_CELL_SIZE_M {
                default_lake().clone()
            } else {
                GridMap::from_geojson(DEFAULT_LAKE_GEOJSON, self.cell_size_m)?
            };
            (map, "embedded Lake Ypacaraí".to_owned())
        } else {
            (
                GridMap::load(Path::new(&self.file), self.cell_size_m)?,
                self.file.clone(),
            )
        };
        LoadedMap::from_map(Arc::new(map), self.cell_size_m, &description)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_rule_for_every_kind_of_map() {
        let lake = MapSource::embedded().load().expect("embedded");
        assert_eq!(lake.map.shape(), (109, 45));
        assert_eq!(lake.georef.cell_size_m(), DEFAULT_LAKE_CELL_SIZE_M);
        let coarse = MapSource {
            file: String::new(),
            cell_size_m: 340.0,
        }
        .load()
        .expect("coarser raster");
        assert!(coarse.map.rows() < 60, "{:?}", coarse.map.shape());
        let dir = std::env::temp_dir().join(format!("hetpatrol-source-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("pond.txt");
        std::fs::write(&path, "0 1 1\n1 1 0\n").expect("write");
        let pond = MapSource {
            file: path.display().to_string(),
            cell_size_m: 4.0,
        }
        .load()
        .expect("text grid");
        assert_eq!(pond.georef.cell_size_m(), 4.0);
        assert_eq!(
            pond.georef.south_west().lat,
            0.0,
            "a text grid has no position"
        );
        let missing = MapSource {
            file: dir.join("none.txt").display().to_string(),
            cell_size_m: 4.0,
        }
        .load()
        .expect_err("missing");
        assert!(missing.to_string().contains("none.txt"), "{missing}");
        let bad = MapSource {
            cell_size_m: 0.0,
            ..MapSource::embedded()
        };
        assert!(bad.load().is_err());
    }
}
