//! The embedded default lake: Lake Ypacaraí (Paraguay), so the main job needs no map file.
//!
//! The outline is our own drawing from published point facts, not a survey and not derived
//! from any existing grid or shapefile:
//!
//! | fact | value | source |
//! |---|---|---|
//! | centre | 25°18′S 57°21′W | <https://en.wikipedia.org/wiki/Ypacara%C3%AD_Lake> |
//! | centre, area | S 25°17′ W 57°20′, ~5 400 ha | Facetti-Masulli et al., *Aspectos hidrológicos del Lago de Ypacaraí* (2006), <https://es.scribd.com/document/561551823/AspectoshidrolgicosdelLagoYpacaraiCasodeEstudio> |
//! | area, shoreline, depth | 60 km², 40 km, mean 2 m / max 3 m | ILEC World Lake Database SAM-08, <https://wldb.ilec.or.jp/Lake/SAM-08> |
//! | extent | "24 km N–S, 6 km E–W", "5 to 6 km" wide | Wikipedia (en, es, it) |
//! | outflow | Río Salado, draining to the north-west | Wikipedia; ILEC |
//! | main inflows | arroyos Yukyry and Pirayú (south) | <https://nanduti.com.py/s-o-s-lago-ypacarai-la-campana-que-busca-preservar-nuestros-recursos-hidricos/> |
//! | Areguá (west/south-west shore) | 25°18′45″S 57°23′10″W | <https://wikipedia.jakami.de/content/wikipedia_de_all_mini_2024-06/A/Aregu%C3%A1>; "am südwestlichen Ufer": <http://paraguay-immobilien.info/angebote/ortsbeschreibung/aregua.html> |
//! | San Bernardino (east shore) | 25°18′S 57°18′W (also given as 25°16′S 57°19′W) | <https://detr.xcv.wiki/wiki/San_Bernardino_(Paraguay)>, <https://www.search.com.vn/wiki/it/San_Bernardino_(Paraguay)> |
//! | Ypacaraí town (south shore) | 25°23′S 57°16′W | <https://en.wikipedia.org/wiki/Ypacarai> |
//!
//! The published figures disagree (areas from 54 to 90 km²; a 24 km length cannot hold
//! together with a 40 km shoreline and 60 km²). We drew an outline about 18 km long
//! (north-north-west to south-south-east) and at most 5.4 km wide, of 63 km² and a 40 km
//! perimeter, which fits ILEC's area and shoreline, the 5–6 km width, the two quoted
//! centres (both on the water) and the towns on the shores they are reported on (each
//! town centre 1–3 km from our shore, on land). Its northern end narrows north-westwards
//! to the Salado outflow; its southern end points south-east at Ypacaraí town, where the
//! Pirayú and Yukyry inflows come in. Expect shore errors of the order of 1 km: the town
//! coordinates are given to the arc-minute (≈ 1.8 km) and are town centres, not shore
//! points, and the lake's marshy ends have no sharp shore at all.
//!
//! Note that the reference implementation's 57×60 map models only the *southern* part of
//! the lake (thesis §3.2), so it is close to square; the whole lake is about three times
//! longer than wide, and so is this grid (109 × 45 cells). Matching the thesis's water
//! cell count therefore makes the long side longer than the thesis map's 60.
use std::sync::OnceLock;

use crate::GridMap;

/// The default lake outline: a GeoJSON `Feature` with one `Polygon` of 33 vertices,
/// `[lon, lat]` WGS-84, exterior ring counter-clockwise (RFC 7946). A hand-drawn
/// approximation from public facts, not survey data; see the module documentation for
/// the facts and their sources.
pub const DEFAULT_LAKE_GEOJSON: &str = r#"{
  "type": "Feature",
  "properties": {
    "name": "Lake Ypacaraí (Lago Ypacaraí), Paraguay",
    "source": "Hand-drawn approximation by the hetpatrol project from public geographic facts (centre coordinates, area, width, shoreline length, positions of Areguá, San Bernardino and Ypacaraí, Salado outflow to the north-west, Yukyry/Pirayú inflows to the south). Not survey data: shore errors of the order of 1 km.",
    "area_km2_published": 60
  },
  "geometry": {
    "type": "Polygon",
    "coordinates": [
      [
        [-57.3549, -25.2214], [-57.3590, -25.2268], [-57.3605, -25.2376], [-57.3610, -25.2503],
        [-57.3615, -25.2629], [-57.3621, -25.2756], [-57.3636, -25.2882], [-57.3668, -25.3008],
        [-57.3668, -25.3135], [-57.3608, -25.3252], [-57.3497, -25.3360], [-57.3412, -25.3469],
        [-57.3326, -25.3568], [-57.3251, -25.3658], [-57.3184, -25.3749], [-57.3122, -25.3821],
        [-57.3052, -25.3848], [-57.2983, -25.3821], [-57.2949, -25.3758], [-57.2963, -25.3667],
        [-57.2997, -25.3559], [-57.3031, -25.3442], [-57.3065, -25.3324], [-57.3098, -25.3207],
        [-57.3128, -25.3090], [-57.3156, -25.2972], [-57.3193, -25.2864], [-57.3238, -25.2756],
        [-57.3293, -25.2647], [-57.3349, -25.2539], [-57.3405, -25.2431], [-57.3450, -25.2331],
        [-57.3495, -25.2250], [-57.3549, -25.2214]
      ]
    ]
  }
}"#;

/// Cell size of the default lake in metres. Chosen so the lake has about as many water
/// cells (2 194) as the thesis map (2 217), which keeps the thesis-scale footprints — a
/// 9×9 drone snapshot, a radius-2 ASV disk — and coverage times comparable. The grid is
/// 109 × 45 cells (18.5 km × 7.7 km with its land margin).
pub const DEFAULT_LAKE_CELL_SIZE_M: f64 = 170.0;

/// The default lake rasterised at [`DEFAULT_LAKE_CELL_SIZE_M`], with its georeference.
/// Built once, on first use.
pub fn default_lake() -> &'static GridMap {
    static LAKE: OnceLock<GridMap> = OnceLock::new();
    LAKE.get_or_init(|| {
        GridMap::from_geojson(DEFAULT_LAKE_GEOJSON, DEFAULT_LAKE_CELL_SIZE_M)
            // A unit test rasterises these two constants, so this cannot fail at run time.
            .expect("the embedded lake outline is valid")
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Cell, Enu, Heading, LatLon};

    #[test]
    fn the_constant_is_a_valid_feature() {
        let doc: serde_json::Value =
            serde_json::from_str(DEFAULT_LAKE_GEOJSON).expect("valid JSON");
        assert_eq!(doc["type"], "Feature");
        assert!(doc["properties"]["name"]
            .as_str()
            .is_some_and(|n| n.contains("Ypacaraí")));
        let ring = doc["geometry"]["coordinates"][0].as_array().expect("ring");
        assert!(
            (21..=41).contains(&ring.len()),
            "20–40 vertices plus the closing one"
        );
        assert!(GridMap::from_geojson(DEFAULT_LAKE_GEOJSON, DEFAULT_LAKE_CELL_SIZE_M).is_ok());
    }

    #[test]
    fn size_and_shape_suit_thesis_scale_parameters() {
        let lake = default_lake();
        let n = lake.water_count();
        assert!((2000..=2500).contains(&n), "{n} water cells");
        assert_eq!(lake.shape(), (109, 45));
        assert!(lake.georeference().is_some());
        // The land margin keeps every water cell off the grid edge.
        let (r0, c0, r1, c1) = lake.water_bounds();
        assert!(r0 >= 1 && c0 >= 1 && r1 <= 107 && c1 <= 43);
    }

    #[test]
    fn area_matches_the_published_figure() {
        let lake = default_lake();
        let s = DEFAULT_LAKE_CELL_SIZE_M;
        let km2 = lake.water_count() as f64 * s * s / 1e6;
        // ILEC World Lake Database: 60 km².
        assert!((45.0..=75.0).contains(&km2), "{km2} km²");
    }

    #[test]
    fn the_lake_is_one_8_connected_water_body() {
        let lake = default_lake();
        let start = lake.water_cells()[0];
        let mut seen = vec![false; lake.rows() * lake.cols()];
        let mut stack = vec![start];
        let mut count = 0;
        while let Some(c) = stack.pop() {
            let Some(i) = lake.index(c) else { continue };
            if seen[i] || !lake.is_water(c) {
                continue;
            }
            seen[i] = true;
            count += 1;
            stack.extend(Heading::ALL.iter().map(|&h| c.offset(h, 1)));
        }
        assert_eq!(count, lake.water_count());
    }

    #[test]
    fn public_landmarks_sit_where_the_sources_say() {
        let lake = default_lake();
        let g = lake.georeference().expect("georeferenced");
        let on_water = |p: LatLon| g.latlon_to_cell(p).is_some_and(|c| lake.is_water(c));
        // Both published lake centres are on the water.
        assert!(on_water(LatLon::new(-25.3, -57.35)));
        assert!(on_water(LatLon::new(-25.2833, -57.3333)));
        // The towns are on land, on the sides of the lake their sources name.
        let aregua = LatLon::new(-25.3125, -57.3861);
        let san_bernardino = LatLon::new(-25.3, -57.3);
        let ypacarai = LatLon::new(-25.3833, -57.2667);
        for town in [aregua, san_bernardino, ypacarai] {
            assert!(!on_water(town), "{town:?} should be on land");
        }
        let centre = lake
            .water_cells()
            .iter()
            .map(|&c| g.cell_to_enu(c))
            .fold(Enu::new(0.0, 0.0), |a, p| Enu::new(a.x + p.x, a.y + p.y));
        let n = lake.water_count() as f64;
        let centre = Enu::new(centre.x / n, centre.y / n);
        // Each town centre is near the water, and on its own side of it.
        let nearest_km = |p: LatLon| {
            let e = g.latlon_to_enu(p);
            lake.water_cells()
                .iter()
                .map(|&c| {
                    let w = g.cell_to_enu(c);
                    (w.x - e.x).hypot(w.y - e.y)
                })
                .fold(f64::INFINITY, f64::min)
                / 1000.0
        };
        for town in [aregua, san_bernardino, ypacarai] {
            assert!(
                nearest_km(town) < 3.5,
                "{town:?} is {} km from water",
                nearest_km(town)
            );
        }
        assert!(
            g.latlon_to_enu(aregua).x < centre.x - 2000.0,
            "Areguá is on the west shore"
        );
        assert!(
            g.latlon_to_enu(san_bernardino).x > centre.x + 2000.0,
            "San Bernardino: east"
        );
        assert!(
            g.latlon_to_enu(ypacarai).y < centre.y - 6000.0,
            "Ypacaraí town: south"
        );
        // The Salado leaves at the north end, which lies north-west of the lake's middle.
        let north_tip = lake.water_cells()[0];
        assert!(north_tip.row <= 2, "only the margin row north of the tip");
        assert!(g.cell_to_enu(north_tip).x < centre.x - 1000.0);
        let south_tip = lake.water_cells()[lake.water_count() - 1];
        assert!(g.cell_to_enu(south_tip).x > centre.x + 1000.0);
        assert!(lake.is_water(Cell::new(north_tip.row + 1, north_tip.col)));
    }
}
