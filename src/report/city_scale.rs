//! What a city costs as it grows: made-up districts of 50, 500, 2 170 and 5 000 buildings
//! ([`crate::world::city::synthetic_district`]), each read and cut into cells, then streamed
//! as the window streams it — the first view's cells, then a walk along the first view's
//! direction, generating every cell within the stream's radius of each spot — and, where a
//! built city's limits allow it, built offline (every cell). Cells per second and the
//! process's resident memory after each stage; what was not measured prints "—".

use std::sync::Arc;
use std::time::Instant;

use glam::DVec2;

use crate::template::DataSet;
use crate::world::city::{CityDrawing, MapOptions, RegionLimits, parse_map, partition_within, synthetic_district};
use crate::world::{
    CityOptions, FIRST_VIEW_RADIUS, STREAM_RADIUS, StreamedCity, WorldError, build_city, generate_around,
};

/// What the report measures.
#[derive(Clone, Debug)]
pub struct CityScaleOptions {
    /// Buildings of each made-up district.
    pub sizes: Vec<usize>,
    /// Metres walked from the first view.
    pub walk: f64,
    /// A spot every this many metres of the walk.
    pub step: f64,
    /// Districts of at most this many cells are also built offline (every cell).
    pub offline_cells: usize,
    /// Seed of the districts and their patches.
    pub seed: u64,
    /// Blocks a side of the grid city built with and without reuse.
    pub grid: usize,
}

impl Default for CityScaleOptions {
    fn default() -> Self {
        Self { sizes: vec![50, 500, 2170, 5000], walk: 400.0, step: 50.0, offline_cells: 20_000, seed: 1, grid: 20 }
    }
}

/// One district's figures.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct CityScaleRow {
    /// Buildings asked of the generator.
    pub buildings_asked: usize,
    /// Buildings in the cleaned map.
    pub buildings: usize,
    /// Cells of the partition.
    pub cells: usize,
    /// The region's bounding box, km².
    pub area_km2: f64,
    /// Reading and partitioning, seconds.
    pub read_partition_s: f64,
    /// Making the city's drawing (each cell's ground kind, the buildings), seconds.
    pub drawing_s: f64,
    /// Resident memory after partitioning, MB (`None`: not measured on this system).
    pub rss_partition_mb: Option<f64>,
    /// The first view's cells (generated before the window opens).
    pub first_cells: usize,
    /// Seconds to generate them.
    pub first_s: f64,
    /// Cells the walk generated.
    pub walk_cells: usize,
    /// Seconds the walk took.
    pub walk_s: f64,
    /// Resident memory after the walk, MB.
    pub rss_walk_mb: Option<f64>,
    /// The offline build's seconds (`None`: not run).
    pub offline_s: Option<f64>,
    /// Patches built offline, or why the build was not run.
    pub offline_note: String,
    /// Resident memory after the offline build, MB.
    pub rss_offline_mb: Option<f64>,
    /// Shared edges between two streamed cells, and of them those without a walker.
    pub streamed_edges: (usize, usize),
    /// Of the shared edges between two streamed cells, those that carry walkers in one city
    /// and none in the other, streamed and built (`None`: not built offline).
    pub edges_differ: Option<usize>,
    /// Streamed cells whose patch is not the built city's (`None`: not built offline).
    pub cells_differ: Option<usize>,
}

/// The grid city built with and without reuse ([`CityOptions::reuse`]).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GridReuse {
    /// Blocks a side, and the partition's cells.
    pub side: usize,
    /// Cells of the partition.
    pub cells: usize,
    /// Cells that took another's patch.
    pub reused: usize,
    /// Seconds to build with reuse, and without.
    pub with_s: f64,
    /// Seconds without reuse.
    pub without_s: f64,
    /// Whether both builds gave the same patch to every cell.
    pub same: bool,
}

/// A `side` × `side` grid of 20 m blocks on whole metres, 12 m streets, as GeoJSON in metres.
#[must_use]
pub fn grid_geojson(side: usize) -> String {
    let mut features = Vec::new();
    for i in 0..side {
        for j in 0..side {
            let (x, y) = (i as f64 * 32.0, j as f64 * 32.0);
            let (x1, y1) = (x + 20.0, y + 20.0);
            features.push(format!(
                r#"{{"type": "Feature", "properties": {{}}, "geometry": {{"type": "Polygon", "coordinates": [[[{x}, {y}], [{x1}, {y}], [{x1}, {y1}], [{x}, {y1}], [{x}, {y}]]]}}}}"#
            ));
        }
    }
    format!(r#"{{"type": "FeatureCollection", "features": [{}]}}"#, features.join(","))
}

/// Builds the grid city with and without reuse.
///
/// # Errors
/// The grid's partition or a cell's generation failed.
pub fn run_grid_reuse(data: &DataSet, opts: &CityScaleOptions) -> Result<GridReuse, WorldError> {
    let map_opts = MapOptions { metres: true, margin: 12.0, ..MapOptions::default() };
    let map = parse_map(&grid_geojson(opts.grid), "grid", None, &map_opts)?;
    let cells = crate::world::city::partition(&map)?;
    let city_opts = CityOptions { seed: opts.seed, ..CityOptions::default() };
    let t = Instant::now();
    let with = build_city(&cells, data, &city_opts)?;
    let with_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let without = build_city(&cells, data, &CityOptions { reuse: false, ..city_opts })?;
    let without_s = t.elapsed().as_secs_f64();
    let same = with.patches.len() == without.patches.len()
        && with.patches.iter().zip(&without.patches).all(|(a, b)| a.patch == b.patch);
    Ok(GridReuse { side: opts.grid, cells: cells.cells.len(), reused: with.stats.reused, with_s, without_s, same })
}

/// The process's resident memory, MB, from `/proc/self/status` (Linux).
fn resident_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Runs the report, calling `progress(line)` before each stage.
///
/// # Errors
/// A district the streamed limits refuse, or a generation that fails.
pub fn run_city_scale(
    data: &DataSet,
    opts: &CityScaleOptions,
    progress: &dyn Fn(&str),
) -> Result<Vec<CityScaleRow>, WorldError> {
    let mut rows = Vec::new();
    for &n in &opts.sizes {
        progress(&format!("{n} buildings: reading and partitioning"));
        let text = synthetic_district(n, opts.seed);
        let t = Instant::now();
        let map_opts = MapOptions { limits: RegionLimits::STREAMED, ..MapOptions::default() };
        let map = parse_map(&text, &format!("synthetic_district({n})"), None, &map_opts)?;
        let cells = partition_within(&map, &RegionLimits::STREAMED)?;
        let read_partition_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let drawing = CityDrawing::new(&map, &cells);
        let drawing_s = t.elapsed().as_secs_f64();
        let (lo, hi) = map.boundary.iter().fold((DVec2::MAX, DVec2::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let mut row = CityScaleRow {
            buildings_asked: n,
            buildings: map.buildings.len(),
            cells: cells.cells.len(),
            area_km2: (hi - lo).x * (hi - lo).y / 1e6,
            read_partition_s,
            drawing_s,
            rss_partition_mb: resident_mb(),
            ..CityScaleRow::default()
        };
        drop(drawing);
        let city_opts = CityOptions { seed: opts.seed, ..CityOptions::default() };
        let built_fits = cells.cells.len() <= opts.offline_cells
            && row.area_km2 * 1e6 <= RegionLimits::BUILT.max_area
            && cells.cells.len() <= RegionLimits::BUILT.max_cells;
        let offline_partition = built_fits.then(|| cells.clone());
        let mut city = StreamedCity::from_cells(map, cells, Arc::new(data.clone()), city_opts.clone())?;
        let (dir, look) = (DVec2::from_angle(city.yaw), city.look);

        progress(&format!("{n} buildings: the first view"));
        let t = Instant::now();
        city.generate_first_view()?;
        row.first_s = t.elapsed().as_secs_f64();
        let StreamedCity { mut generator, centres, .. } = city;
        row.first_cells = generator.generated();

        progress(&format!("{n} buildings: walking {:.0} m", opts.walk));
        let t = Instant::now();
        let steps = (opts.walk / opts.step.max(1.0)).ceil() as usize;
        for k in 0..=steps {
            let at = look + dir * (k as f64 * opts.step);
            generate_around(&mut generator, &centres, at, STREAM_RADIUS, |_, _, _| true)?;
        }
        row.walk_s = t.elapsed().as_secs_f64();
        row.walk_cells = generator.generated() - row.first_cells;
        row.rss_walk_mb = resident_mb();
        // What the walk streamed: each cell's patch, each shared edge between two of them
        // (counted once) and whether it carries walkers.
        let streamed: Vec<Option<crate::world::Placed>> = (0..row.cells).map(|i| generator.placed(i)).collect();
        let empty_face = |p: &crate::world::Placed, e: usize| p.patch.faces[e].pattern.points.is_empty();
        let mut edges = Vec::new();
        for (i, c) in generator.partition().cells.iter().enumerate() {
            for (e, a) in c.edges.iter().enumerate() {
                if let crate::world::city::CellEdge::Shared { cell, .. } = *a
                    && cell > i
                    && let (Some(p), Some(_)) = (&streamed[i], &streamed[cell])
                {
                    edges.push((i, e, empty_face(p, e)));
                }
            }
        }
        row.streamed_edges = (edges.len(), edges.iter().filter(|x| x.2).count());
        drop(generator);

        match offline_partition {
            Some(p) => {
                progress(&format!("{n} buildings: the offline build, {} cells", p.cells.len()));
                let t = Instant::now();
                let city = build_city(&p, data, &city_opts)?;
                row.offline_s = Some(t.elapsed().as_secs_f64());
                row.rss_offline_mb = resident_mb();
                row.edges_differ =
                    Some(edges.iter().filter(|&&(i, e, empty)| empty != empty_face(&city.patches[i], e)).count());
                row.cells_differ = Some(
                    streamed
                        .iter()
                        .zip(&city.patches)
                        .filter(|(s, b)| s.as_ref().is_some_and(|s| s.patch != b.patch))
                        .count(),
                );
                row.offline_note = format!("{} patches", city.patches.len());
            }
            None if row.area_km2 * 1e6 > RegionLimits::BUILT.max_area || row.cells > RegionLimits::BUILT.max_cells => {
                row.offline_note = "refused: beyond a built city's limits (4 km², 50 000 cells)".into();
            }
            None => row.offline_note = format!("not run (over {} cells)", opts.offline_cells),
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The report's tables and how to read them.
#[must_use]
pub fn city_scale_markdown(rows: &[CityScaleRow], grid: &GridReuse, opts: &CityScaleOptions) -> String {
    let dash = || "—".to_string();
    let mb = |v: Option<f64>| v.map_or_else(dash, |v| format!("{v:.0}"));
    let rate = |cells: usize, s: f64| if s > 0.0 && cells > 0 { format!("{:.0}", cells as f64 / s) } else { dash() };
    let table = super::table::markdown_table(
        &[
            "buildings (asked → kept)",
            "cells",
            "region km²",
            "read + partition s",
            "drawing s",
            "MB after",
            "first view: cells, s",
            "walk: cells, s",
            "streamed cells/s",
            "MB after walk",
            "offline build s",
            "offline cells/s",
            "MB after",
            "streamed edges: cut",
            "streamed vs built: edges, cells differ",
        ],
        1,
        rows.iter().map(|r| {
            vec![
                format!("{} → {}", r.buildings_asked, r.buildings),
                r.cells.to_string(),
                format!("{:.2}", r.area_km2),
                format!("{:.2}", r.read_partition_s),
                format!("{:.2}", r.drawing_s),
                mb(r.rss_partition_mb),
                format!("{}, {:.2}", r.first_cells, r.first_s),
                format!("{}, {:.2}", r.walk_cells, r.walk_s),
                rate(r.first_cells + r.walk_cells, r.first_s + r.walk_s),
                mb(r.rss_walk_mb),
                r.offline_s.map_or_else(|| r.offline_note.clone(), |s| format!("{s:.1}")),
                r.offline_s.map_or_else(dash, |s| rate(r.cells, s)),
                mb(r.rss_offline_mb),
                format!(
                    "{} of {} ({:.1} %)",
                    r.streamed_edges.1,
                    r.streamed_edges.0,
                    100.0 * r.streamed_edges.1 as f64 / r.streamed_edges.0.max(1) as f64
                ),
                match (r.edges_differ, r.cells_differ) {
                    (Some(e), Some(c)) => format!("{e}, {c}"),
                    _ => dash(),
                },
            ]
        }),
    );
    format!(
        "Made-up districts (`world::city::synthetic_district(N, {seed})`: lon/lat, a street grid \
turned 17°, perimeter blocks, rows of houses, slabs, squares). Each is read and cut into \
cells within a streamed city's limits, its drawing made (each cell's ground kind: the window \
does this before it opens), then streamed as `city --map` streams it: the cells \
within {first:.0} m of the first view's spot (what is generated before the window opens), \
then a walk of {walk:.0} m along the view, generating every cell within {radius:.0} m of a \
spot every {step:.0} m. Districts within a built city's limits of at most {offline} cells are \
also built offline (every cell, what `city --out` does). Memory is the process's resident set \
after each stage, in one process run from the smallest district up (so it includes what the \
earlier rows left to the allocator). Cells per second count every cell generated in the stage. \
*Streamed edges: cut* counts the shared edges between two streamed cells that carry no walker; \
where the district was also built offline, the last column counts those of them that carry \
walkers in one city and not in the other, and the streamed cells whose patch is not the \
built one's (a cell fails or not given the edges stepped down so far, which depends on the \
order cells were asked for).\n\n{table}\n\n\
**Reuse.** A {side} × {side} grid of 20 m blocks on whole metres (12 m streets) built offline \
with reuse (cells of the same shape and patterns take one patch) and without, in this run: \
{cells} cells, {reused} reused ({share:.1} %), {with_s:.1} s with, {without_s:.1} s without \
(×{ratio:.2}); the two cities are {same} cell for cell. Congruent cells repeat only where \
their edges drew the same of 4 pattern variants and the same door or none (empty and thin \
cells repeat most); on a lon/lat map, whose cells never lie on the same whole-metre offsets, \
nothing repeats.",
        seed = opts.seed,
        first = FIRST_VIEW_RADIUS,
        walk = opts.walk,
        radius = STREAM_RADIUS,
        step = opts.step,
        offline = opts.offline_cells,
        side = grid.side,
        cells = grid.cells,
        reused = grid.reused,
        share = 100.0 * grid.reused as f64 / grid.cells.max(1) as f64,
        with_s = grid.with_s,
        without_s = grid.without_s,
        ratio = grid.without_s / grid.with_s.max(1e-9),
        same = if grid.same { "the same" } else { "NOT the same" },
    )
}
