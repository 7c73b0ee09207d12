//! The top-down city as one call: a map file read, its free space cut into convex cells, a
//! patch generated for every cell; then written as a city file and its drawing. The command
//! line's `city` and the city window share it, so the two can never build different cities.

use std::path::Path;
use std::time::Instant;

use glam::{DVec2, DVec3};

use super::city::{CityMap, MapOptions, Partition, partition, read_map};
use super::city_patches::{City, CityOptions, CityTimings, build_city_journaled};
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
    /// The build's journal file, and how many cells it resumed from it (when one was asked
    /// for). [`CityBuild::write`] removes the file once the city is written.
    pub journal: Option<(std::path::PathBuf, usize)>,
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
/// and generates every cell's patch; `progress(done, total)` counts cells. With `journal`
/// (its path, and a name of the running build, e.g. a hash of the executable), what the build
/// does is kept there as it goes and a build of the same inputs that was killed is resumed
/// from it ([`CityBuild::journal`]; [`CityBuild::write`] removes it once the
/// city is written).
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
    journal: Option<(&Path, &str)>,
) -> Result<CityBuild, super::error::WorldError> {
    let t0 = Instant::now();
    let map = read_map(map_path, boundary, map_opts)?;
    let t1 = Instant::now();
    let cells = partition(&map)?;
    let t2 = Instant::now();
    let identity = match journal {
        Some((_, build)) => build_identity(map_path, boundary, map_opts, data, opts, build)?,
        None => String::new(),
    };
    let (city, journal) =
        build_city_journaled(&cells, data, opts, progress, journal.map(|(j, _)| (j, identity.as_str())))?;
    let t3 = Instant::now();
    let timings = CityTimings {
        read_ms: CityTimings::ms(t1 - t0),
        partition_ms: CityTimings::ms(t2 - t1),
        patches_ms: CityTimings::ms(t3 - t2),
        write_ms: 0.0,
    };
    let journal = journal.map(|(j, resumed)| (j.close(), resumed));
    Ok(CityBuild { map, cells, city, timings, journal })
}

/// What names a build's inputs for its journal: CRC-32s of the map and boundary files' bytes,
/// every option, the whole data set (patterns, templates, catalogue) and `build` (the running
/// executable). A journal of other inputs is started over, never taken up.
fn build_identity(
    map_path: &Path,
    boundary: Option<&Path>,
    map_opts: &MapOptions,
    data: &DataSet,
    opts: &CityOptions,
    build: &str,
) -> Result<String, super::error::WorldError> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|source| {
            super::error::WorldError::from(super::city::CityError::Io { path: p.to_path_buf(), source })
        })
    };
    let mut h = crc32fast::Hasher::new();
    let mut g = crc32fast::Hasher::new();
    let mut feed = |bytes: &[u8]| {
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(bytes);
        g.update(bytes);
        g.update(&(bytes.len() as u64).to_le_bytes());
    };
    feed(&read(map_path)?);
    if let Some(b) = boundary {
        feed(&read(b)?);
    }
    feed(format!("{map_opts:?}|{opts:?}|{data:?}|{}|{build}", env!("CARGO_PKG_VERSION")).as_bytes());
    Ok(format!("{:08x}{:08x}", h.finalize(), g.finalize()))
}

impl CityBuild {
    /// Writes the city file `out` (with `meta` rows: the map's name, the seed, …) and its SVG
    /// drawing `svg` titled after `map_name`, each replaced atomically, then removes the
    /// build's journal; records the write time.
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
        // Both written: the build's journal has done its job.
        if let Some((journal, _)) = &self.journal {
            std::fs::remove_file(journal).map_err(|source| OutputError::Io { path: journal.clone(), source })?;
        }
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

/// Side (m) of the squares [`first_view`] counts walkers in.
const VIEW_BIN: f64 = 20.0;

/// A built city's patches as [`first_view`]'s spots: each patch's centre, weighted by its
/// walkers' trajectories.
#[must_use]
pub fn walker_spots(placed: &[super::population::Placed]) -> Vec<(DVec2, usize)> {
    placed
        .iter()
        .map(|p| {
            let v = p.patch.polygon.vertices();
            (
                p.origin + v.iter().map(|q| q.as_dvec2()).sum::<DVec2>() / v.len().max(1) as f64,
                p.patch.trajectories.len(),
            )
        })
        .collect()
}
/// The first view looks at a spot within this distance (m) of a façade: a street, not the
/// middle of a square.
const VIEW_STREET: f64 = 15.0;
/// How far back and up (m) the first view stands from the spot it looks at.
const VIEW_BACK: f64 = 50.0;
const VIEW_UP: f64 = 30.0;

/// Where the city window's camera starts: its eye (x east, y up, z south, metres), yaw
/// (radians about +y, 0 looks east) and pitch (radians, negative looks down). It looks down at
/// the busiest street of the map's middle — the 20 m square whose 3 × 3 neighbourhood holds
/// the most weight of `spots` (a built city's patch centres weighted by their trajectories,
/// or a streamed city's cell centres weighted 1: cells are small where streets are narrow),
/// among those within a quarter of the map's larger side of
/// its centre and `VIEW_STREET` of a façade (ties to the nearest the centre) — from `VIEW_BACK` away and `VIEW_UP` high, so that the first
/// view shows streets, buildings and people from above the roofs. Of the eight compass
/// directions (east first) it looks along the first whose eye and half-way point stand over
/// free space, not over a building. With no walker anywhere it looks at the map's centre.
#[must_use]
pub fn first_view(map: &CityMap, spots: &[(DVec2, usize)]) -> (DVec3, f64, f64) {
    let (lo, hi) = map.boundary.iter().fold((DVec2::MAX, DVec2::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let centre = if lo.x <= hi.x { (lo + hi) * 0.5 } else { DVec2::ZERO };
    let reach = 0.25 * (hi - lo).max_element().max(VIEW_BIN);
    let bin = |p: DVec2| ((p.x / VIEW_BIN).floor() as i64, (p.y / VIEW_BIN).floor() as i64);
    let mut walkers: std::collections::BTreeMap<(i64, i64), usize> = std::collections::BTreeMap::new();
    for &(at, weight) in spots {
        *walkers.entry(bin(at)).or_default() += weight;
    }
    let middle = |&(x, y): &(i64, i64)| DVec2::new((x as f64 + 0.5) * VIEW_BIN, (y as f64 + 0.5) * VIEW_BIN);
    let score = |&(x, y): &(i64, i64)| {
        let mut n = 0;
        for dx in -1..=1 {
            for dy in -1..=1 {
                n += walkers.get(&(x + dx, y + dy)).copied().unwrap_or(0);
            }
        }
        n
    };
    let index = super::city::BuildingIndex::new(map);
    let on_a_street = |p: DVec2| index.facade_distance(p, VIEW_STREET) < VIEW_STREET;
    let best = walkers
        .keys()
        .filter(|b| middle(b).distance(centre) <= reach && on_a_street(middle(b)))
        .map(|b| (score(b), b))
        .filter(|(n, _)| *n > 0)
        .max_by(|(na, a), (nb, b)| na.cmp(nb).then(middle(b).distance(centre).total_cmp(&middle(a).distance(centre))));
    let target = best.map_or(centre, |(_, b)| middle(b));
    let over_building = |p: DVec2| map.buildings.iter().any(|b| crate::geom::ring_contains(b, p));
    let yaw = (0..8)
        .map(|k| f64::from(k) * std::f64::consts::FRAC_PI_4)
        .find(|&yaw| {
            let back = DVec2::from_angle(yaw) * VIEW_BACK;
            !over_building(target - back) && !over_building(target - 0.5 * back)
        })
        .unwrap_or(0.0);
    let eye = target - DVec2::from_angle(yaw) * VIEW_BACK;
    (DVec3::new(eye.x, VIEW_UP, -eye.y), yaw, -(VIEW_UP / VIEW_BACK).atan())
}
