//! The top-down city as one call: a map file read, its free space cut into convex cells, a
//! patch generated for every cell; then written as a city file and its drawing. The command
//! line's `city` and the city window share it, so the two can never build different cities.

use std::path::Path;
use std::time::Instant;

use glam::{DVec2, DVec3};

use super::city::{CityMap, MapOptions, Partition, partition, read_map};
use super::city_patches::{City, CityOptions, CityTimings, build_city_with_progress};
use super::city_store::{CityStoreError, save_city};
use super::links::{LinkCheck, check_links};
use super::svg::world_svg;
use crate::output::{OutputError, write_atomic};
use crate::template::DataSet;

/// A city built from a map: the map as read, its cells, the placed patches, and how long each
/// stage took.
#[derive(Clone, Debug)]
pub struct CityBuild {
    /// The cleaned map, in local metres.
    pub map: CityMap,
    /// Its free space as convex cells.
    pub cells: Partition,
    /// A patch per cell, placed and linked.
    pub city: City,
    /// `write_ms` is 0 until [`CityBuild::write`] ran.
    pub timings: CityTimings,
}

/// Why a built city could not be written.
#[derive(Debug, thiserror::Error)]
pub enum CityFileError {
    /// The city file could not be written.
    #[error(transparent)]
    Store(#[from] CityStoreError),
    /// The SVG drawing could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Reads the map at `map_path` (with its optional `boundary` file), partitions its free space
/// and generates every cell's patch; `progress(done, total)` counts cells.
///
/// # Errors
/// The map's or partition's [`super::city::CityError`], or a cell's generation error, as a
/// [`super::WorldError`].
pub fn build_city_from_map(
    map_path: &Path,
    boundary: Option<&Path>,
    map_opts: &MapOptions,
    data: &DataSet,
    opts: &CityOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<CityBuild, super::WorldError> {
    let t0 = Instant::now();
    let map = read_map(map_path, boundary, map_opts)?;
    let t1 = Instant::now();
    let cells = partition(&map)?;
    let t2 = Instant::now();
    let city = build_city_with_progress(&cells, data, opts, progress)?;
    let t3 = Instant::now();
    let timings = CityTimings {
        read_ms: CityTimings::ms(t1 - t0),
        partition_ms: CityTimings::ms(t2 - t1),
        patches_ms: CityTimings::ms(t3 - t2),
        write_ms: 0.0,
    };
    Ok(CityBuild { map, cells, city, timings })
}

impl CityBuild {
    /// Writes the city file `out` (with `meta` rows: the map's name, the seed, …) and its SVG
    /// drawing `svg` titled after `map_name`, each replaced atomically; records the write time.
    ///
    /// # Errors
    /// What stopped either file; a file already written stays whole.
    pub fn write(&mut self, out: &Path, svg: &Path, map_name: &str, seed: u64) -> Result<(), CityFileError> {
        let started = Instant::now();
        let meta = [
            ("map", map_name.to_owned()),
            ("seed", seed.to_string()),
            ("buildings", self.map.buildings.len().to_string()),
        ];
        save_city(out, &self.city.patches, &meta)?;
        let title = format!("{map_name}: {} cells, {} buildings", self.city.patches.len(), self.map.buildings.len());
        write_atomic(svg, world_svg(&self.city.patches, &self.map.buildings, &title, 4.0).as_bytes())?;
        self.timings.write_ms = CityTimings::ms(started.elapsed());
        Ok(())
    }

    /// The links between the city's patches, checked.
    #[must_use]
    pub fn links(&self) -> LinkCheck {
        check_links(&self.city.patches)
    }

    /// The build as one JSON object (what `crowdpatch city --json` prints).
    #[must_use]
    pub fn to_json(&self, links: &LinkCheck) -> serde_json::Value {
        serde_json::json!({
            "buildings": self.map.buildings.len(),
            "map": format!("{:?}", self.map.stats),
            "free_area": self.cells.free_area,
            "triangles": self.cells.stats.triangles,
            "stats": self.city.stats,
            "links": links,
            "timings_ms": self.timings,
        })
    }
}

/// Where a camera overlooking the whole of `map` stands (x east, y up, z south, metres) and
/// how far it looks down (pitch, radians): back from the middle by 0.6 of the map's larger
/// side, as high as 0.45 of it.
#[must_use]
pub fn overview_eye(map: &CityMap) -> (DVec3, f64) {
    let (lo, hi) = map.boundary.iter().fold((DVec2::MAX, DVec2::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let centre = (lo + hi) * 0.5;
    let size = (hi - lo).max_element().max(20.0);
    (DVec3::new(centre.x - 0.6 * size, 0.45 * size, -centre.y), -0.55)
}
