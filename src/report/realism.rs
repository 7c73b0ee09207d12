//! Are the walkers believable? What they do, measured the way real pedestrians are measured
//! (path straightness, speed, nearest neighbours, groups), next to the figures of real
//! recordings (ETH and UCY, as issue 13 gives them).
//!
//! Every source is a [`Population`] played at 10 Hz: walkers are followed by id, so a path is
//! chained through the links of the patches it crosses, exactly as the runtime hands it over.
//! A library patch is loaded alone (its walkers enter and leave at its faces); the street is
//! streamed around a standing camera; a city is loaded whole.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use glam::{DVec2, Vec2};
use serde::Serialize;

use crate::library::random_input;
use crate::patch::{GenerationConfig, generate};
use crate::stats::quantile_sorted;
use crate::template::DataSet;
use crate::world::city::{MapOptions, partition, read_map};
use crate::world::{
    CityOptions, PatchLibrary, Placed, Population, StreetConfig, StreetLayout, StreetRecipe, StreetWorld, WalkerView,
    build_city,
};

use super::plot::{Panel, Series};

/// What a realism report measures.
#[derive(Clone, Debug)]
pub struct RealismOptions {
    /// Seconds each source is watched after its warm-up.
    pub seconds: f64,
    /// Seconds played before watching (walkers already walking, the street's band full).
    pub warm_up: f64,
    /// Sampling step, s.
    pub dt: f64,
    /// Library patches generated for the library source (street template).
    pub patches: usize,
    /// Seed of every source: the library's draws, the street's layout, the city's patches.
    pub seed: u64,
    /// The street's band around the standing camera, m each way.
    pub street_half_band: f64,
}

impl Default for RealismOptions {
    fn default() -> Self {
        Self { seconds: 180.0, warm_up: 30.0, dt: 0.1, patches: 100, seed: 1, street_half_band: 160.0 }
    }
}

/// Straightness windows, s.
pub const SHORT_WINDOW: f64 = 8.0;
pub const LONG_WINDOW: f64 = 30.0;
/// Walking together: within this distance (m) ...
pub const GROUP_DISTANCE: f64 = 2.0;
/// ... with velocities closer than this (m/s) ...
pub const GROUP_VELOCITY: f64 = 0.5;
/// ... for at least this long (s).
pub const GROUP_SECONDS: f64 = 8.0;

/// Quantiles of one measure (`None`: nothing to measure).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Spread {
    /// Values measured.
    pub count: usize,
    /// 1st percentile, in the measure's unit.
    pub p01: Option<f64>,
    /// 10th percentile.
    pub p10: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 90th percentile.
    pub p90: Option<f64>,
    /// 99th percentile.
    pub p99: Option<f64>,
}

impl Spread {
    fn of(values: &mut [f64]) -> Self {
        values.sort_by(f64::total_cmp);
        let q = |q: f64| (!values.is_empty()).then(|| quantile_sorted(values, q));
        Self { count: values.len(), p01: q(0.01), p10: q(0.1), median: q(0.5), p90: q(0.9), p99: q(0.99) }
    }
}

/// One source's measures.
#[derive(Clone, Debug, Serialize)]
pub struct RealismRow {
    /// What was watched, in words (`library: …`, `street: …`, `city: …`).
    pub source: String,
    /// Walkers seen, and walker-samples.
    pub walkers: usize,
    /// Walker-samples: one per walker present per sampling step.
    pub samples: usize,
    /// Path length over straight-line displacement in consecutive windows of each walker's
    /// path (8 s and 30 s).
    pub straightness_8s: Spread,
    /// The same over 30 s windows (`LONG_WINDOW`); 1 is a straight line.
    pub straightness_30s: Spread,
    /// Each walker's path length over the time it was seen (walkers seen ≥ 2 s), m/s.
    pub speed: Spread,
    /// Each walker-sample's distance to its nearest other walker, m.
    pub nearest: Spread,
    /// Share of walkers seen ≥ `GROUP_SECONDS` that walked with someone: within
    /// `GROUP_DISTANCE` of them with velocities within `GROUP_VELOCITY` for
    /// `GROUP_SECONDS` on end.
    pub group_share: Option<f64>,
    /// Cumulative distributions for the plot: (value, share ≤ value).
    #[serde(skip)]
    pub cdf_8s: Vec<(f64, f64)>,
    /// Cumulative distribution of the nearest-neighbour distances (m, capped at 5 m), for the
    /// plot; not serialised.
    #[serde(skip)]
    pub cdf_nearest: Vec<(f64, f64)>,
}

/// Walker-samples of a source, by id, in time order.
#[derive(Default)]
struct Watch {
    tracks: HashMap<u64, Vec<DVec2>>,
    nearest: Vec<f64>,
    /// Per pair walking together now: consecutive samples so far.
    together: HashMap<(u64, u64), usize>,
    grouped: std::collections::HashSet<u64>,
    samples: usize,
}

impl Watch {
    /// One sample of every walker (world positions and velocities).
    fn add(&mut self, views: &[WalkerView], dt: f64) {
        let mut points: Vec<(DVec2, Vec2, u64)> = views.iter().map(|v| (v.world(), v.velocity, v.id)).collect();
        for &(p, _, id) in &points {
            self.tracks.entry(id).or_default().push(p);
        }
        self.samples += points.len();
        // Nearest neighbours and close pairs by a sweep along x.
        points.sort_by(|a, b| a.0.x.total_cmp(&b.0.x));
        let mut now = HashMap::new();
        let need = (GROUP_SECONDS / dt).round() as usize;
        for i in 0..points.len() {
            let (p, v, id) = points[i];
            let mut best = f64::INFINITY;
            // Sorted by x: past a gap in x wider than the nearest so far, nothing is nearer.
            for &(q, _, _) in points[..i].iter().rev() {
                if p.x - q.x >= best {
                    break;
                }
                best = best.min(p.distance(q));
            }
            for &(q, u, other) in &points[i + 1..] {
                if q.x - p.x >= best.max(GROUP_DISTANCE) {
                    break;
                }
                let d = p.distance(q);
                best = best.min(d);
                // Each close pair once (from its western member).
                if d < GROUP_DISTANCE && f64::from(v.distance(u)) < GROUP_VELOCITY {
                    let key = (id.min(other), id.max(other));
                    let run = self.together.get(&key).copied().unwrap_or(0) + 1;
                    if run >= need {
                        self.grouped.insert(key.0);
                        self.grouped.insert(key.1);
                    }
                    now.insert(key, run);
                }
            }
            if best.is_finite() {
                self.nearest.push(best);
            }
        }
        self.together = now;
    }

    fn row(mut self, source: &str, dt: f64) -> RealismRow {
        let window = |w: f64| (w / dt).round() as usize;
        let (short, long) = (window(SHORT_WINDOW), window(LONG_WINDOW));
        let (mut s8, mut s30, mut speed) = (Vec::new(), Vec::new(), Vec::new());
        let mut long_enough = 0;
        let length = |p: &[DVec2]| p.windows(2).map(|w| w[0].distance(w[1])).sum::<f64>();
        for (id, path) in &self.tracks {
            let seen = (path.len().saturating_sub(1)) as f64 * dt;
            if seen >= 2.0 {
                speed.push(length(path) / seen);
            }
            if seen >= GROUP_SECONDS {
                long_enough += 1;
            } else {
                self.grouped.remove(id);
            }
            for (n, out) in [(short, &mut s8), (long, &mut s30)] {
                for w in path.windows(n + 1).step_by(n.max(1)) {
                    let displacement = w[0].distance(w[n]);
                    if displacement > 1e-6 {
                        out.push(length(w) / displacement);
                    }
                }
            }
        }
        let cdf = |v: &[f64], cap: f64| {
            let n = v.len().max(1) as f64;
            let step = (v.len() / 200).max(1);
            v.iter().enumerate().step_by(step).map(|(i, &x)| (x.min(cap), (i + 1) as f64 / n)).collect::<Vec<_>>()
        };
        let straightness_8s = Spread::of(&mut s8);
        let nearest = Spread::of(&mut self.nearest);
        RealismRow {
            source: source.to_owned(),
            walkers: self.tracks.len(),
            samples: self.samples,
            cdf_8s: cdf(&s8, 3.0),
            cdf_nearest: cdf(&self.nearest, 5.0),
            straightness_8s,
            straightness_30s: Spread::of(&mut s30),
            speed: Spread::of(&mut speed),
            nearest,
            group_share: (long_enough > 0).then(|| self.grouped.len() as f64 / f64::from(long_enough)),
        }
    }
}

/// Plays `population` from its time on and watches it.
fn watch_population(population: &mut Population, opts: &RealismOptions, source: &str) -> RealismRow {
    let t0 = population.time();
    population.advance(t0 + opts.warm_up);
    let mut watch = Watch::default();
    let mut views = Vec::new();
    let steps = (opts.seconds / opts.dt).round() as usize;
    for k in 1..=steps {
        population.advance(t0 + opts.warm_up + k as f64 * opts.dt);
        population.evaluate(&mut views);
        watch.add(&views, opts.dt);
    }
    watch.row(source, opts.dt)
}

/// Library patches of the street template, each loaded alone, 1 km apart.
pub fn library_row(data: &DataSet, opts: &RealismOptions) -> Result<RealismRow, String> {
    let template = data.template("street")?;
    let config = GenerationConfig::default();
    let period = 10.0;
    let mut population = Population::new(period, 0.0);
    let mut made = 0u64;
    for i in 0..(opts.patches as u64 * 4) {
        if made as usize == opts.patches {
            break;
        }
        let Ok(input) = random_input(template, data, opts.seed, opts.seed.wrapping_add(i), period, &config) else {
            continue;
        };
        let Ok(patch) = generate(&input, template, data, &config) else { continue };
        let faces = patch.polygon.len();
        population.load(Placed {
            id: made,
            patch: Arc::new(patch),
            origin: DVec2::new(made as f64 * 1000.0, 0.0),
            neighbours: vec![None; faces],
        });
        made += 1;
    }
    Ok(watch_population(&mut population, opts, &format!("library: {made} street patches, each alone")))
}

/// The shipped endless street around a standing camera.
pub fn street_row(data: &Arc<DataSet>, opts: &RealismOptions) -> Result<RealismRow, String> {
    let recipe = StreetRecipe::endless_street(data).map_err(|e| e.to_string())?;
    let layout = Arc::new(
        StreetLayout::new(recipe, Arc::clone(data), opts.seed, GenerationConfig::default())
            .map_err(|e| e.to_string())?,
    );
    let config = StreetConfig {
        view_ahead: opts.street_half_band,
        view_behind: opts.street_half_band,
        threads: 0,
        ..StreetConfig::default()
    };
    let mut world = StreetWorld::new(layout, Arc::new(PatchLibrary::new()), config, 0.0).map_err(|e| e.to_string())?;
    world.update(0.0, 0.0, 0.0).map_err(|e| e.to_string())?;
    world.settle().map_err(|e| e.to_string())?;
    let mut watch = Watch::default();
    let mut views = Vec::new();
    let steps = ((opts.warm_up + opts.seconds) / opts.dt).round() as usize;
    let skip = (opts.warm_up / opts.dt).round() as usize;
    for k in 1..=steps {
        world.update(0.0, 0.0, k as f64 * opts.dt).map_err(|e| e.to_string())?;
        if k > skip {
            world.evaluate(&mut views);
            watch.add(&views, opts.dt);
        }
    }
    let band = 2.0 * opts.street_half_band;
    Ok(watch.row(&format!("street: the endless street, {band:.0} m around a standing camera"), opts.dt))
}

/// A city built from `map` (GeoJSON), loaded whole.
pub fn city_row(data: &DataSet, map: &Path, opts: &RealismOptions) -> Result<RealismRow, String> {
    let city_map = read_map(map, None, &MapOptions::default()).map_err(|e| e.to_string())?;
    let cells = partition(&city_map).map_err(|e| e.to_string())?;
    let city_opts = CityOptions { seed: opts.seed, ..CityOptions::default() };
    let city = build_city(&cells, data, &city_opts).map_err(|e| e.to_string())?;
    let mut population = Population::new(city_opts.period, 0.0);
    let n = city.patches.len();
    for p in city.patches {
        population.load(p);
    }
    let name = map.file_name().map_or_else(|| map.display().to_string(), |f| f.to_string_lossy().into_owned());
    Ok(watch_population(&mut population, opts, &format!("city: {name}, {n} cells")))
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    crate::stats::measured(v, digits)
}

/// The rows as markdown, with the real pedestrians' figures beside them.
#[must_use]
pub fn realism_markdown(rows: &[RealismRow], opts: &RealismOptions) -> String {
    let mut s = format!(
        "Each source is played at {dt} s steps for {secs:.0} s after a {warm:.0} s warm-up, walkers followed by id \
         (a path is chained through the links it crosses). Straightness: path length over straight-line \
         displacement in consecutive {SHORT_WINDOW:.0} s and {LONG_WINDOW:.0} s windows of each walker's path. \
         Speed: each walker's path length over the time it was seen (walkers seen ≥ 2 s). Nearest neighbour: each \
         walker-sample's distance to its nearest other walker. Group share: walkers seen ≥ {GROUP_SECONDS:.0} s that \
         stayed within {GROUP_DISTANCE} m of someone with velocities within {GROUP_VELOCITY} m/s for \
         {GROUP_SECONDS:.0} s on end.\n\n",
        dt = opts.dt,
        secs = opts.seconds,
        warm = opts.warm_up
    );
    let header = [
        "source",
        "walkers",
        "8 s windows",
        "straightness 8 s median",
        "p90",
        "p99",
        "30 s windows",
        "30 s median",
        "30 s p90",
        "speed median (m/s)",
        "speed p10–p90",
        "NN p1 (m)",
        "NN median (m)",
        "in groups",
    ];
    let mut body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.source.clone(),
                r.walkers.to_string(),
                r.straightness_8s.count.to_string(),
                fmt(r.straightness_8s.median, 3),
                fmt(r.straightness_8s.p90, 3),
                fmt(r.straightness_8s.p99, 2),
                r.straightness_30s.count.to_string(),
                fmt(r.straightness_30s.median, 3),
                fmt(r.straightness_30s.p90, 2),
                fmt(r.speed.median, 2),
                format!("{}–{}", fmt(r.speed.p10, 2), fmt(r.speed.p90, 2)),
                fmt(r.nearest.p01, 2),
                fmt(r.nearest.median, 2),
                r.group_share.map_or_else(|| fmt(None, 0), |g| format!("{:.1} %", g * 100.0)),
            ]
        })
        .collect();
    body.push(vec![
        "real pedestrians (ETH, UCY; figures from issue 13, not measured here)".into(),
        "—".into(),
        "—".into(),
        "1.01".into(),
        "1.04".into(),
        "—".into(),
        "—".into(),
        "—".into(),
        "—".into(),
        "1.05–1.47".into(),
        "—".into(),
        "0.36–0.48".into(),
        "—".into(),
        "22–44 %".into(),
    ]);
    s.push_str(&super::table::markdown_table(&header, 1, body.into_iter()));
    s
}

/// The plot: straightness (8 s) and nearest-neighbour distance, as cumulative shares.
#[must_use]
pub fn realism_panels(rows: &[RealismRow]) -> Vec<Panel> {
    let series = |f: fn(&RealismRow) -> &Vec<(f64, f64)>| {
        rows.iter()
            .map(|r| Series { label: r.source.split(':').next().unwrap_or("").to_owned(), points: f(r).clone() })
            .collect()
    };
    vec![
        Panel {
            title: "path straightness, 8 s windows (share ≤ x; real median 1.01)".into(),
            x_label: "path length / displacement".into(),
            log_x: false,
            series: series(|r| &r.cdf_8s),
        },
        Panel {
            title: "nearest neighbour (share ≤ x; real p1 0.36–0.48 m)".into(),
            x_label: "distance (m)".into(),
            log_x: false,
            series: series(|r| &r.cdf_nearest),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(id: u64, p: DVec2, v: Vec2) -> WalkerView {
        WalkerView { id, patch: 0, trajectory: 0, lap: 0, local: Vec2::ZERO, origin: p, velocity: v }
    }

    /// The measures on walkers whose answers are known by hand: one walking straight, one
    /// zig-zagging, two walking side by side 1 m apart.
    #[test]
    fn hand_made_walkers_measure_what_they_are() {
        let dt = 0.1;
        let mut watch = Watch::default();
        for k in 0..=400 {
            let t = k as f64 * dt;
            // Zig-zag: 1 m/s along x, ±0.5 m across with a 4 s period (triangle wave).
            let phase = (t / 4.0).fract();
            let y = if phase < 0.5 { phase * 2.0 - 0.5 } else { 1.5 - phase * 2.0 } * 0.5;
            watch.add(
                &[
                    view(1, DVec2::new(t, 100.0), Vec2::X),
                    view(2, DVec2::new(t, 200.0 + y), Vec2::X),
                    view(3, DVec2::new(t, 300.0), Vec2::X),
                    view(4, DVec2::new(t, 301.0), Vec2::X),
                ],
                dt,
            );
        }
        let row = watch.row("test", dt);
        assert_eq!(row.walkers, 4);
        // 5 windows of 8 s per walker in 40 s.
        assert_eq!(row.straightness_8s.count, 20);
        // Straight walkers: exactly 1; the zig-zag goes 0.5 m across per 2 m along, and an
        // 8 s window (two of its periods) ends where it started across: √(2² + 0.5²) / 2.
        assert!((row.straightness_8s.p10.unwrap() - 1.0).abs() < 1e-9);
        let zig = (4.25f64).sqrt() / 2.0;
        assert!((row.straightness_8s.p99.unwrap() - zig).abs() < 1e-6, "{:?}", row.straightness_8s);
        assert!((row.speed.median.unwrap() - 1.0).abs() < 1e-9);
        // Walkers 3 and 4 are each other's nearest at 1 m; 1 and 2 are ~100 m from anyone.
        assert!((row.nearest.p01.unwrap() - 1.0).abs() < 1e-9);
        assert_eq!(row.group_share, Some(0.5), "two of four walk together");
    }
}
