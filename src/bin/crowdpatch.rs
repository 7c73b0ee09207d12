//! The crowdpatch command line: bake, verify, inspect and export patch libraries, and
//! measure what accuracy costs.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crowdpatch::crowd::asset_db::{AssetDb, assets_markdown, assets_report};
use crowdpatch::export::{ExportStream, patch_svg};
use crowdpatch::library::{BakeOptions, BakeSummary, LibraryStore, ShardSpec, bake, merge};
use crowdpatch::limits::{MAX_THREADS, PERIOD_MAX, PERIOD_MIN, STEP_MAX, STEP_MIN};
use crowdpatch::output::{FileKind, OutputFile};
use crowdpatch::patch::GenerationConfig;
use crowdpatch::report::{
    AccuracyOptions, WorldReportOptions, accuracy_markdown, crowd_markdown, crowd_statistics, plot_accuracy,
    plot_panels, run_accuracy, run_world_report, world_markdown, world_panels,
};
use crowdpatch::template::DataSet;
use crowdpatch::world::city::{MapOptions, partition, read_map};
use crowdpatch::world::{
    CameraPath, CityOptions, CityTimings, DURATION_RANGE, HeadlessOptions, HeadlessReport, Placed, RecordingFormat,
    RecordingOptions, StreetConfig, StreetLayout, StreetRecipe, build_city_with_progress, check_links, gallery,
    open_city, run_headless_with_progress, save_city, street_stretch, world_svg, write_glb_points, write_placed,
    write_recording,
};

#[derive(Parser)]
#[command(name = "crowdpatch", version, about = "Crowd patches: periodic crowds for infinite worlds")]
struct Cli {
    /// Read patterns/ and templates/ from this folder instead of the embedded defaults.
    #[arg(long, global = true)]
    data: Option<PathBuf>,
    #[cfg(feature = "window")]
    #[command(flatten)]
    window: WindowArgs,
    /// No command: open the endless street in a window (as `crowdpatch street`).
    #[command(subcommand)]
    command: Option<Command>,
}

/// Options of the window (with no command, or `street` without `--headless`).
#[cfg(feature = "window")]
#[derive(clap::Args, Clone, Debug)]
struct WindowArgs {
    /// Window size in pixels, 16..=8192.
    #[arg(long, global = true, default_value_t = 1280, allow_negative_numbers = true, value_parser = pixels())]
    width: u32,
    #[arg(long, global = true, default_value_t = 720, allow_negative_numbers = true, value_parser = pixels())]
    height: u32,
    /// Render this many frames (1..=1000000), then write `--screenshot`.
    #[arg(long, global = true, allow_negative_numbers = true, value_parser = whole::<u32>(1, 1_000_000))]
    screenshot_after: Option<u32>,
    /// Where `--screenshot-after` writes its PNG.
    #[arg(long, global = true, default_value = "screenshot.png")]
    screenshot: PathBuf,
    /// Close the window after the screenshot (or at the end of `--script`).
    #[arg(long, global = true)]
    exit: bool,
    /// A fly-through (RON, see templates/scripts/) instead of the keyboard and mouse.
    #[arg(long, global = true)]
    script: Option<PathBuf>,
    /// Where the viewer's settings persist (default: ~/.config/crowdpatch/viewer.ron).
    #[arg(long, global = true)]
    settings: Option<PathBuf>,
    /// Neither read nor write the settings file (a run from the defaults).
    #[arg(long, global = true)]
    no_settings: bool,
    /// Force the LOD debug colouring (book Fig. 7.5).
    #[arg(long, global = true)]
    lod_debug_colours: bool,
    /// The effects the scene calls for (RON, e.g. templates/effects/street.ron); they replace
    /// the saved ones for this run.
    #[arg(long, global = true)]
    effects: Option<PathBuf>,
    /// Write every frame interval (ms) as JSON here when the window closes.
    #[arg(long, global = true)]
    frames_json: Option<PathBuf>,
    /// The asset database (built on first use).
    #[arg(long, global = true, default_value = "out/assets.db")]
    assets: PathBuf,
}

#[derive(Subcommand)]
enum Command {
    /// Bake, verify and draw a small demo library: the whole pipeline, no set-up.
    Demo {
        /// Folder for demo.db, the SVG drawings and the export.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Patches per template, 1..=1000.
        #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = whole::<u64>(1, 1000))]
        count: u64,
    },
    /// Generate a patch library offline (parallel, deterministic, resumable).
    Bake {
        #[arg(long)]
        template: String,
        /// Patches in the library, 1..=1000000.
        #[arg(long, allow_negative_numbers = true, value_parser = whole::<u64>(1, 1_000_000))]
        count: u64,
        /// Any 64-bit seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
        /// Period π in seconds, 2..=60 (the book's is 10).
        #[arg(
            long,
            default_value_t = 10.0,
            allow_negative_numbers = true,
            value_parser = f64_in("the period", PERIOD_MIN, PERIOD_MAX, "s")
        )]
        period: f64,
        /// Worker threads, 0..=256 (0: one per core).
        #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = threads())]
        threads: usize,
        /// Phase-grid step of the collision avoidance, seconds, 0.01..=0.5 (rounded so that it
        /// divides the period).
        #[arg(
            long,
            default_value_t = 0.1,
            allow_negative_numbers = true,
            value_parser = f64_in("the phase step", STEP_MIN, STEP_MAX, "s")
        )]
        step: f64,
        /// Bake only shard I of N (e.g. 0/4): the ids ⌊count·I/N⌋ .. ⌊count·(I+1)/N⌋, exactly
        /// as a single bake makes them; join the N files with `crowdpatch merge`.
        #[arg(long)]
        shard: Option<ShardSpec>,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Join the shard files of one `bake --shard I/N` into the library a single bake writes.
    Merge {
        /// The N shard files, in any order.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Re-verify every patch of a library; exits non-zero on any violation.
    Verify {
        library: PathBuf,
        /// Print every violation, not only the first of each patch.
        #[arg(long)]
        all: bool,
    },
    /// Describe one patch and draw it as SVG (like the book's Fig. 7.11), or list the ids;
    /// exits non-zero on a patch that is damaged or not fit to use.
    Inspect {
        library: PathBuf,
        /// The patch to describe.
        #[arg(long, required_unless_present = "list", conflicts_with = "list")]
        patch: Option<u64>,
        /// List every stored patch: id, template, walkers present and library key.
        #[arg(long)]
        list: bool,
        #[arg(long, requires = "patch")]
        svg: Option<PathBuf>,
    },
    /// Export patches as JSON (schema `crowdpatch-export` v1, see the README).
    Export {
        library: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Sampling step of trajectories, seconds, 0.001..=60.
        #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = sample_dt())]
        sample_dt: f64,
        /// Export only these patch ids (default: all).
        #[arg(long)]
        patch: Vec<u64>,
        /// What to write: `json`, the export schema; or a trajectory file, frame by frame every
        /// `--sample-dt` seconds: `csv` (frame,id,x,y,vx,vy, the layout of the ETH/UCY
        /// pedestrian recordings) or `jsonl` (one JSON object per frame).
        #[arg(long, value_enum, default_value_t = ExportFormat::Json)]
        format: ExportFormat,
        /// Recorded time of a `csv` or `jsonl` file, seconds, 0..=3600 (default: one period).
        #[arg(long, allow_negative_numbers = true, value_parser = seconds())]
        seconds: Option<f64>,
    },
    /// Walk the endless street. `--headless` runs it without a window and reports the
    /// streaming and population counters.
    Street {
        /// Run without a window (the only mode until the renderer lands).
        #[arg(long)]
        headless: bool,
        /// Simulated seconds, 0..=86400.
        #[arg(
            long,
            default_value_t = 60.0,
            allow_negative_numbers = true,
            value_parser = f64_in("the duration", 0.0, 86_400.0, "s")
        )]
        duration: f64,
        /// Camera speed along the street, m/s, -1000..=1000 (1.5 walking, 30 flying; negative:
        /// westward).
        #[arg(
            long,
            default_value_t = 1.5,
            allow_hyphen_values = true,
            value_parser = f64_in("the camera speed", -1000.0, 1000.0, "m/s")
        )]
        camera_speed: f64,
        /// World seed (any 64-bit number).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Metres of street in view ahead of the camera, 8..=10000.
        #[arg(
            long,
            default_value_t = 320.0,
            allow_negative_numbers = true,
            value_parser = f64_in("the view distance", 8.0, 10_000.0, "m")
        )]
        view_distance: f64,
        /// Worker threads generating patches, 0..=256 (0: one per core).
        #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = threads())]
        threads: usize,
        /// A world recipe (default: the shipped templates/worlds/endless_street.ron).
        #[arg(long)]
        recipe: Option<PathBuf>,
        /// Run as fast as possible instead of pacing 60 steps to a real second (generation
        /// then falls behind by design: not-ready steps are expected).
        #[arg(long)]
        fast: bool,
        /// Keep the street's patches in this file between runs (the window's and the
        /// headless runs'): a warm start reads them instead of generating them. A file of
        /// another world, data set or build, or a damaged one, is rebuilt.
        #[arg(long)]
        library: Option<PathBuf>,
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Build a city top-down from building footprints (GeoJSON): the free space cut into
    /// convex cells, every cell a patch, written to one file.
    City {
        /// Building footprints: RFC 7946 GeoJSON, Polygon and MultiPolygon, WGS84 lon/lat.
        #[arg(long)]
        map: PathBuf,
        /// The city file to write (replaced atomically). Without it the city opens in a window.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The city's boundary polygon (GeoJSON); default: the buildings' bounding box plus
        /// `--margin`.
        #[arg(long)]
        boundary: Option<PathBuf>,
        /// Coordinates are already projected, in metres.
        #[arg(long)]
        metres: bool,
        /// Margin around the buildings when no boundary is given, metres, 0..=10000.
        #[arg(
            long,
            default_value_t = 20.0,
            allow_negative_numbers = true,
            value_parser = f64_in("the margin", 0.0, 10_000.0, "m")
        )]
        margin: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// SVG drawing of the cells and trajectories (default: OUT with .svg).
        #[arg(long)]
        svg: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        /// Replace `--out` or `--svg` even if it is a crowdpatch database of another kind (a
        /// patch library, an asset database).
        #[arg(long)]
        force: bool,
    },
    /// Export a placed world (patches with origins, and their links) as JSON.
    ExportWorld {
        #[command(flatten)]
        source: WorldSource,
        #[arg(long)]
        out: PathBuf,
        /// Sampling step of trajectories, seconds, 0.001..=60.
        #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = sample_dt())]
        sample_dt: f64,
        /// What to write: `json`, the export schema; or a trajectory file, frame by frame every
        /// `--sample-dt` seconds: `csv` (frame,id,x,y,vx,vy, the layout of the ETH/UCY
        /// pedestrian recordings) or `jsonl` (one JSON object per frame).
        #[arg(long, value_enum, default_value_t = ExportFormat::Json)]
        format: ExportFormat,
        /// Recorded time of a `csv` or `jsonl` file, seconds, 0..=3600 (default: one period).
        #[arg(long, allow_negative_numbers = true, value_parser = seconds())]
        seconds: Option<f64>,
    },
    /// Export a library's patches, a street stretch or a city as glTF 2.0 (GLB): the ground,
    /// static objects, and every walker and endogenous person as an animated marker
    /// (`--points`; skinned humans are not exported yet).
    ExportGltf {
        /// Export the patches of this library, side by side (see `--patch`).
        #[arg(long, conflicts_with_all = ["street", "city"])]
        library: Option<PathBuf>,
        /// With `--library`: only these patch ids (default: all).
        #[arg(long, requires = "library")]
        patch: Vec<u64>,
        #[command(flatten)]
        source: WorldSource,
        /// Walkers as animated markers (required: skinned humans are not exported yet).
        #[arg(long)]
        points: bool,
        #[arg(long)]
        out: PathBuf,
        /// Time between animation keyframes, seconds, 0.001..=60.
        #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = sample_dt())]
        sample_dt: f64,
        /// Animated time, seconds, 0..=3600 (default: one period).
        #[arg(long, allow_negative_numbers = true, value_parser = seconds())]
        seconds: Option<f64>,
    },
    /// Render a scene file headless into a PNG (the three-LOD renderer with shadows; needs a
    /// GPU adapter — Mesa's lavapipe will do).
    #[cfg(feature = "render")]
    Render {
        /// Scene file (RON), e.g. templates/scenes/three_lods.ron.
        #[arg(long)]
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Image size in pixels, 16..=8192.
        #[arg(long, default_value_t = 1280, allow_negative_numbers = true, value_parser = pixels())]
        width: u32,
        #[arg(long, default_value_t = 720, allow_negative_numbers = true, value_parser = pixels())]
        height: u32,
        /// Animation clock, seconds, 0..=86400 (default: the scene's).
        #[arg(long, allow_negative_numbers = true, value_parser = f64_in("the animation clock", 0.0, 86_400.0, "s"))]
        time: Option<f64>,
        /// Colour humans by LOD (book Fig. 7.5: deformable blue, rigid red, impostor green).
        #[arg(long)]
        lod_debug: bool,
        /// Skin deformable meshes in a compute pre-pass instead of the vertex shader.
        #[arg(long)]
        compute_skinning: bool,
        /// The asset database (built on first use).
        #[arg(long, default_value = "out/assets.db")]
        db: PathBuf,
    },
    /// Measure accuracy against time. With no kind: every measurement (accuracy, world,
    /// realism, assets, render, street), then `report/index.md` joining their tables and plots.
    Report {
        #[command(subcommand)]
        what: Option<ReportKind>,
    },
}

#[derive(Subcommand)]
enum ReportKind {
    /// Rendering accuracy against time on this machine's GPU: all deformable / rigid /
    /// impostor and the LOD mix over a sweep of distances for 200, 2,000, 20,000 humans (GPU
    /// timestamps, PSNR and silhouette IoU against all-deformable), shadow-map size × PCF
    /// samples, and Table 7.1's "max displayable at 30 Hz".
    #[cfg(feature = "render")]
    Render {
        /// Image size in pixels, 16..=8192.
        #[arg(long, default_value_t = 640, allow_negative_numbers = true, value_parser = pixels())]
        width: u32,
        #[arg(long, default_value_t = 360, allow_negative_numbers = true, value_parser = pixels())]
        height: u32,
        /// Crowd sizes, comma-separated, 1 to 16 of them, each 1..=1000000.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "200,2000,20000",
            allow_negative_numbers = true,
            value_parser = whole::<u32>(1, 1_000_000)
        )]
        counts: Vec<u32>,
        /// Timed frames per configuration, 1..=1000. Times are medians from 5 frames on; with
        /// fewer, the report gives (and says it gives) their mean.
        #[arg(long, default_value_t = 2, allow_negative_numbers = true, value_parser = frames())]
        frames: u32,
        /// Skin in a compute pre-pass instead of the vertex shader.
        #[arg(long)]
        compute_skinning: bool,
        #[arg(long, default_value = "out/assets.db")]
        db: PathBuf,
        /// Folder for render.md, render.json and render.png.
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Also save every measured frame as a PNG in this folder.
        #[arg(long)]
        images: Option<PathBuf>,
    },
    /// Are the walkers believable? Path straightness (8 s and 30 s windows), speed, nearest
    /// neighbours and groups of library patches, the street and a city, next to real
    /// pedestrians' figures.
    Realism {
        /// Seconds each source is watched (after a 30 s warm-up), 10–3600.
        #[arg(long, default_value_t = 180.0, allow_negative_numbers = true, value_parser = f64_in("the watch", 10.0, 3600.0, "s"))]
        seconds: f64,
        /// Street library patches generated for the library source, 1–1000.
        #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = whole::<usize>(1, 1000))]
        patches: usize,
        /// The map the city source is built from (GeoJSON).
        #[arg(long, default_value = "maps/blocks.geojson")]
        map: PathBuf,
        /// Folder for realism.md, realism.json and realism.png.
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Print the rows as one JSON object (`{"rows": [...]}`) instead of markdown.
        #[arg(long)]
        json: bool,
    },
    /// Sweep the phase-grid step and the iteration cap of collision avoidance.
    Accuracy {
        #[arg(long, default_value = "street")]
        template: String,
        /// Inputs drawn per row (and per template in the generation table), 1–1000.
        #[arg(long, default_value_t = 40, allow_negative_numbers = true, value_parser = whole::<usize>(1, 1000))]
        patches: usize,
        /// Folder for accuracy.md and accuracy.png.
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Print the sweep's rows as one JSON object (`{"rows": [...]}`) instead of markdown.
        #[arg(long)]
        json: bool,
    },
    /// The book's Table 7.1 measured on our virtual humans: storage per second of animation
    /// and frequency per representation, triangles per LOD, the asset database's size and
    /// load time. Builds the database on first use.
    Assets {
        /// The asset database (built here if missing, rebuilt if outdated or corrupt).
        #[arg(long, default_value = "out/assets.db")]
        db: PathBuf,
        /// Write assets.md here too.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// The endless street as the window draws it: fps of the book's scene (≈ 500 visible
    /// patches, 750 walkers) at 1280×720 and 640×360, headless and in the window under Xvfb,
    /// and frame pacing over a scripted 2-minute fly-through at 30 m/s.
    #[cfg(feature = "render")]
    Street {
        #[arg(long, default_value = "out/assets.db")]
        db: PathBuf,
        /// Folder for street.md and street.json.
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Seconds of the fly-through, 1..=3600.
        #[arg(
            long,
            default_value_t = 120.0,
            allow_negative_numbers = true,
            value_parser = f64_in("the fly-through", 1.0, 3600.0, "s")
        )]
        fly_seconds: f64,
        /// Measured headless frames per size, 1..=1000 (medians from 5 frames on; with fewer,
        /// their mean, and the report says so).
        #[arg(long, default_value_t = 20, allow_negative_numbers = true, value_parser = frames())]
        frames: u32,
        /// Skip the runs of the real window under xvfb-run.
        #[arg(long)]
        no_window: bool,
        /// Measure nothing: write street.md again from the measurements in OUT/street.json.
        #[arg(long)]
        from_json: bool,
    },
    /// Join the reports already in OUT into OUT/index.md (what `report` does last).
    Index {
        #[arg(long, default_value = "report")]
        out: PathBuf,
    },
    /// Pattern variants against library reuse and generation time; view distance against
    /// the cost of a streaming step.
    World {
        /// Metres flown per variant count, 100..=1000000.
        #[arg(
            long,
            default_value_t = 3000.0,
            allow_negative_numbers = true,
            value_parser = f64_in("the distance", 100.0, 1e6, "m")
        )]
        distance: f64,
        /// Folder for world.md and world.png.
        #[arg(long, default_value = "report")]
        out: PathBuf,
    },
}

/// The value parser of every `f64` flag: a finite number in `lo..=hi` (NaN and ±∞ refused),
/// with an error naming `what` the flag is, its range and its unit.
fn f64_in(
    what: &'static str,
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> std::result::Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let range = format!("{what} must be a number in [{lo}, {hi}] {unit}");
        match text.trim().parse::<f64>() {
            Ok(x) if x.is_finite() && (lo..=hi).contains(&x) => Ok(x),
            Ok(_) => Err(format!("{text} is out of range: {range}")),
            Err(_) => Err(format!("`{text}` is not a number: {range}")),
        }
    }
}

/// The value parser of every whole-number flag with a range: `lo..=hi` (a negative number
/// gets the range in its error too, not "invalid digit").
fn whole<T>(lo: i64, hi: i64) -> clap::builder::RangedI64ValueParser<T>
where
    T: TryFrom<i64> + Clone + Send + Sync + 'static,
    <T as TryFrom<i64>>::Error: Send + Sync + 'static + std::error::Error + ToString,
{
    clap::builder::RangedI64ValueParser::<T>::new().range(lo..=hi)
}

/// Worker threads: 0 (one per core) to [`MAX_THREADS`].
fn threads() -> clap::builder::RangedI64ValueParser<usize> {
    whole(0, MAX_THREADS as i64)
}

/// Image and window sides, pixels.
#[cfg(feature = "render")]
fn pixels() -> clap::builder::RangedI64ValueParser<u32> {
    whole(16, 8192)
}

/// Timed frames of the reports.
#[cfg(feature = "render")]
fn frames() -> clap::builder::RangedI64ValueParser<u32> {
    whole(1, 1000)
}

/// Sampling steps of exported trajectories, seconds.
fn sample_dt() -> impl Fn(&str) -> std::result::Result<f64, String> + Clone + Send + Sync + 'static {
    f64_in("the sampling step", 0.001, 60.0, "s")
}

/// This build's identity for patch caches: a hash of the running executable (any rebuild
/// gets a new one, so a cache never outlives the code that generated it).
fn build_identity() -> Result<String> {
    let exe = std::env::current_exe().context("finding the running executable")?;
    let bytes = std::fs::read(&exe).with_context(|| format!("reading {}", exe.display()))?;
    Ok(format!("{:08x}-{}", crc32fast::hash(&bytes), bytes.len()))
}

/// The street's patch library: in memory, or backed by the cache file at `path`.
fn patch_library(
    layout: &StreetLayout,
    path: Option<&Path>,
    quiet: bool,
) -> Result<Arc<crowdpatch::world::PatchLibrary>> {
    use crowdpatch::world::{CacheOpen, PatchCache, PatchLibrary, cache_identity};
    let Some(path) = path else { return Ok(Arc::new(PatchLibrary::new())) };
    let (cache, how) = PatchCache::open(path, &cache_identity(layout, &build_identity()?))?;
    if !quiet {
        match how {
            CacheOpen::Created => eprintln!("patch cache {}: new", path.display()),
            CacheOpen::Reused { patches } => eprintln!("patch cache {}: {patches} patches", path.display()),
            CacheOpen::Rebuilt { why } => eprintln!("patch cache {}: rebuilt ({why})", path.display()),
        }
    }
    Ok(Arc::new(PatchLibrary::with_cache(cache)))
}

/// Patches `ids` of `store`, each checked as `crowdpatch verify` checks it, laid side by side
/// ([`gallery`]); an empty selection is an error.
fn library_gallery(store: &LibraryStore, ids: &[u64]) -> Result<Vec<Placed>> {
    let patches = ids.iter().map(|&id| Ok((id, Arc::new(store.get_fit(id)?)))).collect::<Result<Vec<_>>>()?;
    if patches.is_empty() {
        bail!("{} holds no patch to export", store.path().display());
    }
    Ok(gallery(patches))
}

/// Where `export-world` and `export-gltf` take their world from.
#[derive(clap::Args, Clone, Debug)]
struct WorldSource {
    /// Export a stretch of the endless street.
    #[arg(long, requires_all = ["from", "to"], conflicts_with = "city")]
    street: bool,
    /// West end of the stretch, metres, -1000000..=1000000.
    #[arg(long, allow_hyphen_values = true, value_parser = street_x())]
    from: Option<f64>,
    /// East end of the stretch, metres, -1000000..=1000000, at most 20000 m east of `--from`.
    #[arg(long, allow_hyphen_values = true, value_parser = street_x())]
    to: Option<f64>,
    /// Export a city built by `crowdpatch city`.
    #[arg(long)]
    city: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads, 0..=256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = threads())]
    threads: usize,
    #[arg(long)]
    recipe: Option<PathBuf>,
}

impl WorldSource {
    /// The files it reads (what an output must not be).
    fn inputs(&self) -> Vec<&Path> {
        self.city.iter().map(PathBuf::as_path).chain(self.recipe.as_deref()).collect()
    }

    /// The placed patches of the stretch or city (never empty).
    fn placed(&self, data: DataSet) -> Result<Vec<Placed>> {
        let placed = match (self.street, &self.city) {
            (true, None) => {
                let (from, to) = (self.from.unwrap_or(0.0), self.to.unwrap_or(0.0));
                let most = crowdpatch::world::MAX_STRETCH;
                if !(from < to && to - from <= most) {
                    bail!(
                        "--from {from} --to {to}: the stretch must run west to east (--from < --to) and be at most {most} m long; narrow it"
                    );
                }
                let layout = street_layout(data, self.recipe.as_deref(), self.seed)?;
                street_stretch(layout, from, to, self.threads, CameraPath::Forward)?
            }
            (false, Some(db)) => open_city(db)?,
            _ => bail!("say what to export: `--street --from X0 --to X1` or `--city city.db`"),
        };
        if placed.is_empty() {
            bail!("nothing to export: the stretch or city holds no patch");
        }
        Ok(placed)
    }
}

/// Recorded time of a trajectory file, seconds.
fn seconds() -> impl Fn(&str) -> std::result::Result<f64, String> + Clone + Send + Sync + 'static {
    f64_in("the recorded time", DURATION_RANGE.0, DURATION_RANGE.1, "s")
}

/// What `export` and `export-world` write.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ExportFormat {
    Json,
    Csv,
    Jsonl,
}

impl ExportFormat {
    /// The trajectory-file format, `None` for the export schema.
    fn recording(self) -> Option<RecordingFormat> {
        match self {
            Self::Json => None,
            Self::Csv => Some(RecordingFormat::Csv),
            Self::Jsonl => Some(RecordingFormat::Jsonl),
        }
    }
}

/// `--seconds` only means something for a trajectory file; a recording too long for its
/// frame step is refused before any work.
fn check_seconds(format: ExportFormat, seconds: Option<f64>, frame_dt: f64) -> Result<()> {
    let Some(duration) = seconds else { return Ok(()) };
    if format == ExportFormat::Json {
        bail!("--seconds sets the recorded time of a trajectory file: add --format csv or --format jsonl");
    }
    RecordingOptions { frame_dt, duration, start: 0.0 }.frames()?;
    Ok(())
}

/// Writes the trajectory file of `placed` to `out` (atomically), `seconds` long (default:
/// one period), a frame every `frame_dt`; `done` runs before the summary is printed.
fn record(
    placed: &[Placed],
    frame_dt: f64,
    seconds: Option<f64>,
    format: RecordingFormat,
    out: &Path,
    done: impl FnOnce(),
) -> Result<()> {
    let period = placed.first().map_or(0.0, |p| p.patch.period());
    let opts = RecordingOptions { frame_dt, duration: seconds.unwrap_or(period), start: 0.0 };
    let mut file = OutputFile::create(out)?;
    let (_, summary) =
        write_recording(placed, &opts, format, &mut file).with_context(|| format!("writing {}", out.display()))?;
    file.commit()?;
    done();
    println!(
        "recorded {} walkers over {} frames ({} rows) to {}",
        summary.walkers,
        summary.frames,
        summary.rows,
        out.display()
    );
    Ok(())
}

/// Positions along the endless street, metres.
fn street_x() -> impl Fn(&str) -> std::result::Result<f64, String> + Clone + Send + Sync + 'static {
    f64_in("a position along the street", -1e6, 1e6, "m")
}

fn load_data(dir: Option<&Path>) -> Result<DataSet> {
    match dir {
        Some(d) => DataSet::load_dir(d).with_context(|| format!("loading data from {}", d.display())),
        None => DataSet::embedded().context("loading the embedded data"),
    }
}

/// Writes `bytes` to `path` atomically (see [`crowdpatch::output`]).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(crowdpatch::output::write_atomic(path, bytes)?)
}

/// Refuses, before any work, an output path that would lose data (see
/// [`crowdpatch::output::check_output`]).
fn check_output(path: &Path, writing: FileKind, inputs: &[&Path], force: bool) -> Result<()> {
    Ok(crowdpatch::output::check_output(path, writing, inputs, force)?)
}

/// A measured number, or "—" where there was nothing to measure (±∞ or NaN: no pair of
/// walkers, no patch).
fn measured(x: f64, digits: usize) -> String {
    crowdpatch::stats::measured(Some(x), digits)
}

fn print_summary(s: &BakeSummary, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(s)?);
        return Ok(());
    }
    println!(
        "baked {} `{}` patches this run ({} in the file, resumed from id {}) on {} threads in {:.2} s",
        s.generated_this_run, s.template, s.count, s.resumed_from, s.threads, s.total_seconds
    );
    // Times of this run's ids only: a run that resumed a finished file timed none ("—").
    let timed = s.generated_this_run + s.failed > 0;
    let ms = |x: f64| if timed { format!("{x:.2}") } else { "—".into() };
    println!(
        "generation time per patch: median {} ms, p99 {} ms, mean {} ms, max {} ms",
        ms(s.ms_median),
        ms(s.ms_p99),
        ms(s.ms_mean),
        ms(s.ms_max)
    );
    println!(
        "walkers present per patch: {} on average; rejected draws: {}; failed ids: {}; file: {} bytes",
        if s.count > 0 { format!("{:.1}", s.walkers_present_mean) } else { "—".into() },
        s.rejected_draws,
        s.failed,
        s.file_bytes
    );
    for (kind, n) in &s.rejections {
        println!("  rejected {n} × {kind}");
    }
    Ok(())
}

/// The one progress bar of every long command: on stderr (indicatif draws nothing when stderr
/// is not a terminal), counting `unit`s.
fn progress(len: u64, message: &str, unit: &str, hidden: bool) -> ProgressBar {
    if hidden {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{per_sec}}, eta {{eta}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(message.to_owned());
    bar
}

/// Generates a city's patches behind a progress bar of its cells.
fn build_city_progress(
    cells: &crowdpatch::world::city::Partition,
    data: &DataSet,
    opts: &CityOptions,
    quiet: bool,
) -> Result<crowdpatch::world::City> {
    let bar = progress(cells.cells.len() as u64, "generating the city's patches", "cells", quiet);
    let report = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let city = build_city_with_progress(cells, data, opts, &report)?;
    bar.finish_and_clear();
    Ok(city)
}

/// `ids` without repeats, in the order first given.
fn once_each(ids: Vec<u64>) -> Vec<u64> {
    let mut seen = std::collections::HashSet::new();
    ids.into_iter().filter(|id| seen.insert(*id)).collect()
}

fn run_bake(data: &DataSet, opts: &BakeOptions, out: &Path, quiet: bool) -> Result<BakeSummary> {
    let ids = opts.ids();
    let bar = progress(ids.end - ids.start, &format!("baking {}", opts.template), "patches", quiet);
    let summary = bake(data, opts, out, &|done| bar.set_position(done - ids.start))
        .with_context(|| format!("baking {}", out.display()))?;
    bar.finish_and_clear();
    Ok(summary)
}

/// Verifies every patch of a library; returns (patches, patches with violations).
fn run_verify(library: &Path, all: bool) -> Result<(u64, u64)> {
    let store = LibraryStore::open_read_only(library)?;
    if !store.has_checksums() {
        println!(
            "{}: schema version {} has no patch checksums: flipped bits that still decode cannot be detected; bake the library again to add them",
            library.display(),
            store.schema_version()
        );
    }
    let (mut total, mut bad) = (0u64, 0u64);
    let mut worst_gap = f64::INFINITY;
    let bar = progress(store.count()?, "verifying", "patches", false);
    store
        .for_each(|id, patch| {
            total += 1;
            bar.inc(1);
            match patch {
                Ok(p) => {
                    // The library's one fitness check (its settings, then verify()), the same
                    // that export applies.
                    let check = store.check(&p);
                    worst_gap = worst_gap.min(check.stats.min_walker_distance);
                    if !check.is_fit() {
                        bad += 1;
                        let shown = if all { check.problems.len() } else { 1 };
                        for v in check.problems.iter().take(shown) {
                            bar.suspend(|| println!("patch {id}: {v}"));
                        }
                    }
                }
                Err(e) => {
                    bad += 1;
                    bar.suspend(|| println!("patch {id}: {e}"));
                }
            }
        })
        .with_context(|| format!("reading {}", library.display()))?;
    bar.finish_and_clear();
    println!(
        "{}: {total} patches verified, {bad} with violations; closest walkers {} m apart",
        library.display(),
        measured(worst_gap, 3)
    );
    Ok((total, bad))
}

fn street_layout(data: DataSet, recipe: Option<&Path>, seed: u64) -> Result<Arc<StreetLayout>> {
    let recipe = match recipe {
        Some(p) => StreetRecipe::load(p, &data)?,
        None => StreetRecipe::endless_street(&data)?,
    };
    Ok(Arc::new(StreetLayout::new(recipe, Arc::new(data), seed, GenerationConfig::default())?))
}

fn print_headless(r: &HeadlessReport) {
    println!(
        "street: {:.0} s simulated at {} m/s, {} steps{}, {:.2} s wall",
        r.duration,
        r.camera_speed,
        r.steps,
        if r.real_time { " paced to real time" } else { " as fast as possible" },
        r.wall_seconds
    );
    println!(
        "  patches: {} loaded, {} generated, {} evicted; at most {} in view, {} in memory",
        r.patches_loaded, r.patches_generated, r.patches_evicted, r.patches_in_view_max, r.patches_in_memory_max
    );
    // No request: no hit rate; nothing generated: no generation time ("—", not 0).
    let requests = r.library_hits + r.library_misses;
    let generated = r.patches_generated > 0;
    let gen_ms = |x: f64| if generated { format!("{x:.2}") } else { "—".into() };
    println!(
        "  library: {} hits, {} misses (hit rate {} %), {} patches held; generation p50 {} ms, p99 {} ms",
        r.library_hits,
        r.library_misses,
        if requests > 0 { format!("{:.1}", 100.0 * r.hit_rate) } else { "—".into() },
        r.library_patches,
        gen_ms(r.generation_ms_p50),
        gen_ms(r.generation_ms_p99)
    );
    println!(
        "  walkers: {} alive (max {}), {} hand-offs, {} entered, {} left at the region's boundary",
        r.walkers_alive, r.walkers_alive_max, r.handoffs, r.walkers_entered, r.walkers_left
    );
    println!(
        "  lost {}, duplicated {}, broken links {}, steps with a patch in view not ready {} (all must be 0); warm-up {:.0} ms",
        r.walkers_lost, r.walkers_duplicated, r.broken_links, r.not_ready_steps, r.warm_up_ms
    );
}

fn run() -> Result<ExitCode> {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // A value out of range: one line naming the flag, the value and the range (clap
        // would add a usage hint below it).
        Err(e) if e.kind() == clap::error::ErrorKind::ValueValidation => {
            let text = e.to_string();
            eprintln!("{} (`--help` gives every range)", text.lines().next().unwrap_or("error: a value is invalid"));
            return Ok(ExitCode::from(2));
        }
        Err(e) => e.exit(),
    };
    let data = load_data(cli.data.as_deref())?;
    #[cfg(feature = "window")]
    let window = cli.window.clone();
    let Some(command) = cli.command else {
        #[cfg(feature = "window")]
        return open_street_window(&window, data, None, 1, 0, None);
        #[cfg(not(feature = "window"))]
        bail!("this build has no window (feature `window`); see `crowdpatch --help` for the headless commands");
    };
    match command {
        Command::Demo { out, count } => {
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let mut failed = 0;
            for template in ["street", "crossing", "building", "plaza"] {
                let db = out.join(format!("{template}.db"));
                let opts = BakeOptions::new(template, count, 1, 10.0);
                let summary = run_bake(&data, &opts, &db, false)?;
                print_summary(&summary, false)?;
                let (_, bad) = run_verify(&db, false)?;
                failed += bad;
                let store = LibraryStore::open_read_only(&db)?;
                if let Some(&id) = store.ids()?.first() {
                    let patch = store.get(id)?;
                    let svg = out.join(format!("{template}.svg"));
                    write_atomic(&svg, patch_svg(&patch, &format!("{template} patch {id}")).as_bytes())?;
                    println!("drew {}", svg.display());
                }
            }
            println!("demo written to {}", out.display());
            Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        Command::Bake { template, count, seed, out, period, threads, step, shard, json } => {
            // --period and --step are in range (clap checked them); their grid is checked too,
            // before any file is created.
            let mut opts = BakeOptions::new(&template, count, seed, period);
            opts.threads = threads;
            opts.config.step = step;
            opts.shard = shard;
            let summary = run_bake(&data, &opts, &out, json)?;
            print_summary(&summary, json)?;
            if summary.failed > 0 {
                eprintln!(
                    "warning: {} ids could not be generated in {} draws each and are missing from {}",
                    summary.failed,
                    crowdpatch::library::MAX_DRAWS,
                    out.display()
                );
                return Ok(ExitCode::FAILURE);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Verify { library, all } => {
            let (_, bad) = run_verify(&library, all)?;
            Ok(if bad == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        Command::Inspect { library, patch, list, svg } => {
            if let Some(path) = &svg {
                check_output(path, FileKind::Other, &[library.as_path()], false)?;
            }
            let store = LibraryStore::open_read_only(&library)?;
            if list {
                // The rows' columns only: listing reads no blob (verify checks them).
                let entries = store.list()?;
                for e in &entries {
                    println!(
                        "patch {}: template `{}`, {:.1} walkers present, key {}",
                        e.id, e.template, e.walkers, e.key
                    );
                }
                println!("{}: {} patches", library.display(), entries.len());
                return Ok(ExitCode::SUCCESS);
            }
            let Some(patch) = patch else { bail!("give --patch ID or --list") };
            let p = store.get(patch)?;
            // The library's one fitness check, as verify and export apply it.
            let report = store.check(&p);
            println!(
                "patch {patch}: template `{}`, {} faces, {} static and {} endogenous objects, {} trajectories, {:.1} walkers present",
                p.template,
                p.faces.len(),
                p.statics.len(),
                p.endogenous.len(),
                p.trajectories.len(),
                p.mean_walkers_present()
            );
            for (i, f) in p.faces.iter().enumerate() {
                println!(
                    "  face {i}: pattern {} ({} crossings{})",
                    f.pattern.id(),
                    f.pattern.points.len(),
                    if f.reversed { ", reversed" } else { "" }
                );
            }
            // A patch without walkers has no speeds to report ("—", not 0).
            let walkers = !p.trajectories.is_empty();
            let stat = |x: f64, digits: usize| if walkers { measured(x, digits) } else { "—".into() };
            println!(
                "  verify: {} problems; closest walkers {} m; speeds {}–{} m/s; max acceleration {} m/s²",
                report.problems.len(),
                stat(report.stats.min_walker_distance, 3),
                stat(report.stats.min_speed, 2),
                stat(report.stats.max_speed, 2),
                stat(report.stats.max_acceleration, 2)
            );
            for v in &report.problems {
                println!("  patch {patch}: {v}");
            }
            if let Some(path) = svg {
                write_atomic(&path, patch_svg(&p, &format!("{} patch {patch}", p.template)).as_bytes())?;
                println!("drew {}", path.display());
            }
            Ok(if report.is_fit() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        Command::Merge { shards, out, json } => {
            let inputs: Vec<&Path> = shards.iter().map(PathBuf::as_path).collect();
            check_output(&out, FileKind::Library, &inputs, false)?;
            let summary = merge(&shards, &out).with_context(|| format!("merging into {}", out.display()))?;
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            } else {
                println!(
                    "merged {} shards into {}: {} patches ({} ids failed in their shard, as they would in one bake), {} bytes",
                    summary.shards,
                    out.display(),
                    summary.patches,
                    summary.missing_ids,
                    summary.file_bytes
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Export { library, out, sample_dt, patch, format, seconds } => {
            check_seconds(format, seconds, sample_dt)?;
            check_output(&out, FileKind::Other, &[library.as_path()], false)?;
            let store = LibraryStore::open_read_only(&library)?;
            let ids = if patch.is_empty() { store.ids()? } else { once_each(patch) };
            if let Some(format) = format.recording() {
                record(&library_gallery(&store, &ids)?, sample_dt, seconds, format, &out, || ())?;
                return Ok(ExitCode::SUCCESS);
            }
            let meta = store.meta();
            // Streamed: one patch in memory at a time; the file is moved into place only when
            // whole, so a refused patch half-way leaves nothing behind.
            let bar = progress(ids.len() as u64, "exporting", "patches", false);
            let writing = || format!("writing {}", out.display());
            let mut file = OutputFile::create(&out)?;
            let mut doc = ExportStream::begin(&mut file, meta.period, &meta.config.limits).with_context(writing)?;
            for &id in &ids {
                // The same check as `crowdpatch verify` (checksum, library settings, verify()):
                // the error names the file, the patch and what to do.
                let patch = store.get_fit(id)?;
                doc.patch(id, &patch, [0.0, 0.0], sample_dt).with_context(writing)?;
                bar.inc(1);
            }
            doc.finish(&[]).with_context(writing)?;
            file.commit()?;
            bar.finish_and_clear();
            println!("exported {} patches to {}", ids.len(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Street {
            headless,
            duration,
            camera_speed,
            seed,
            view_distance,
            threads,
            recipe,
            fast,
            library,
            json,
        } => {
            if let Some(path) = &library {
                let inputs: Vec<&Path> = recipe.iter().map(PathBuf::as_path).collect();
                check_output(path, FileKind::Cache, &inputs, false)?;
            }
            if !headless {
                #[cfg(feature = "window")]
                return open_street_window(&window, data, recipe.as_deref(), seed, threads, library.as_deref());
                #[cfg(not(feature = "window"))]
                bail!("this build has no window (feature `window`); run `crowdpatch street --headless`");
            }
            let layout = street_layout(data, recipe.as_deref(), seed)?;
            let street = StreetConfig { view_ahead: view_distance, threads, ..StreetConfig::default() };
            let library = patch_library(&layout, library.as_deref(), json)?;
            let opts = HeadlessOptions {
                duration,
                camera_speed,
                street,
                real_time: !fast,
                library,
                ..HeadlessOptions::default()
            };
            let bar = progress(0, "walking the street", "steps", json);
            let r = run_headless_with_progress(layout, &opts, &|step, steps| {
                bar.set_length(steps);
                bar.set_position(step);
            })?;
            bar.finish_and_clear();
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                print_headless(&r);
            }
            let problems = r.problems();
            for p in &problems {
                eprintln!("error: {p}");
            }
            Ok(if problems.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
        }
        Command::City { map, out, boundary, metres, margin, seed, svg, json, force } => {
            let Some(out) = out else {
                #[cfg(feature = "window")]
                return open_city_window(
                    &window,
                    data,
                    &map,
                    &MapOptions { metres, margin, ..MapOptions::default() },
                    boundary.as_deref(),
                    seed,
                );
                #[cfg(not(feature = "window"))]
                bail!("this build has no window (feature `window`); give --out city.db to build the city file");
            };
            let svg = svg.unwrap_or_else(|| out.with_extension("svg"));
            // Before any work: neither output may replace an input, each other, or a database
            // of another kind.
            let inputs: Vec<&Path> = std::iter::once(map.as_path()).chain(boundary.as_deref()).collect();
            check_output(&out, FileKind::City, &inputs, force)?;
            if svg == out {
                bail!("--svg and --out are the same file ({}); give two different paths", out.display());
            }
            check_output(&svg, FileKind::Other, &[inputs.as_slice(), &[out.as_path()]].concat(), force)?;
            let t0 = Instant::now();
            let opts = MapOptions { metres, margin, ..MapOptions::default() };
            let city_map = read_map(&map, boundary.as_deref(), &opts)?;
            let t1 = Instant::now();
            let cells = partition(&city_map)?;
            let t2 = Instant::now();
            let city = build_city_progress(&cells, &data, &CityOptions { seed, ..CityOptions::default() }, json)?;
            let t3 = Instant::now();
            let meta = [
                ("map", map.display().to_string()),
                ("seed", seed.to_string()),
                ("buildings", city_map.buildings.len().to_string()),
            ];
            save_city(&out, &city.patches, &meta)?;
            let title =
                format!("{}: {} cells, {} buildings", map.display(), city.patches.len(), city_map.buildings.len());
            write_atomic(&svg, world_svg(&city.patches, &city_map.buildings, &title, 4.0).as_bytes())?;
            let t4 = Instant::now();
            let timings = CityTimings {
                read_ms: CityTimings::ms(t1 - t0),
                partition_ms: CityTimings::ms(t2 - t1),
                patches_ms: CityTimings::ms(t3 - t2),
                write_ms: CityTimings::ms(t4 - t3),
            };
            let links = check_links(&city.patches);
            if json {
                let v = serde_json::json!({
                    "buildings": city_map.buildings.len(),
                    "map": format!("{:?}", city_map.stats),
                    "free_area": cells.free_area,
                    "triangles": cells.stats.triangles,
                    "stats": city.stats,
                    "links": links,
                    "timings_ms": timings,
                });
                println!("{v}");
            } else {
                let s = &city.stats;
                println!("city: {} buildings ({:?})", city_map.buildings.len(), city_map.stats);
                println!(
                    "  {} triangles → {} convex cells ({} thin), free area {:.1} m²",
                    cells.stats.triangles, s.cells, s.thin_cells, cells.free_area
                );
                println!(
                    "  {} patches, {} trajectories, {:.1} walkers present on average; {} of {} shared edges carry walkers, {} doors; {} edges emptied in {} rounds",
                    s.patches,
                    s.trajectories,
                    s.walkers,
                    s.shared_edges_with_walkers,
                    s.shared_edges,
                    s.doors,
                    s.edges_emptied,
                    s.rounds
                );
                if !s.failures.is_empty() {
                    println!("  cell generations that emptied edges, by cause: {:?}", s.failures);
                }
                println!(
                    "  links: {} (unlinked {}), jumps ≤ {:.1e} m, {:.1e} s, {:.3} m/s",
                    links.links, links.unlinked, links.position, links.time, links.velocity
                );
                println!(
                    "  time: read {:.1} ms, triangulate + merge {:.1} ms, patches {:.1} ms, write {:.1} ms",
                    timings.read_ms, timings.partition_ms, timings.patches_ms, timings.write_ms
                );
                println!("wrote {} and {}", out.display(), svg.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::ExportGltf { library, patch, source, points, out, sample_dt, seconds } => {
            if !points {
                bail!(
                    "export-gltf writes walkers as animated markers only (skinned humans are not exported yet): add --points"
                );
            }
            let opts = RecordingOptions { frame_dt: sample_dt, duration: seconds.unwrap_or(0.0), start: 0.0 };
            opts.frames()?;
            let mut inputs = source.inputs();
            inputs.extend(library.as_deref());
            check_output(&out, FileKind::Other, &inputs, false)?;
            let placed = match &library {
                Some(lib) => {
                    let store = LibraryStore::open_read_only(lib)?;
                    let ids = if patch.is_empty() { store.ids()? } else { once_each(patch) };
                    library_gallery(&store, &ids)?
                }
                None => source.placed(data)?,
            };
            let period = placed[0].patch.period();
            let opts = RecordingOptions { duration: seconds.unwrap_or(period), ..opts };
            let mut file = OutputFile::create(&out)?;
            let (_, summary) =
                write_glb_points(&placed, &opts, &mut file).with_context(|| format!("writing {}", out.display()))?;
            file.commit()?;
            println!(
                "exported {} patches to {}: {} walkers and {} endogenous people over {} frames, {} static objects, {} bytes",
                placed.len(),
                out.display(),
                summary.walkers,
                summary.endogenous,
                summary.frames,
                summary.statics,
                summary.bytes
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::ExportWorld { source, out, sample_dt, format, seconds } => {
            check_seconds(format, seconds, sample_dt)?;
            check_output(&out, FileKind::Other, &source.inputs(), false)?;
            // A 20 km stretch takes seconds: say what is going on.
            let spinner = ProgressBar::new_spinner().with_message("generating the stretch and writing the export…");
            spinner.enable_steady_tick(std::time::Duration::from_millis(120));
            let placed = source.placed(data)?;
            if let Some(format) = format.recording() {
                spinner.set_message("recording the walkers…");
                record(&placed, sample_dt, seconds, format, &out, || spinner.finish_and_clear())?;
                return Ok(ExitCode::SUCCESS);
            }
            // Streamed: one patch's samples in memory at a time, the file moved into place
            // only when whole.
            let mut file = OutputFile::create(&out)?;
            write_placed(&placed, sample_dt, &mut file).with_context(|| format!("writing {}", out.display()))?;
            file.commit()?;
            spinner.finish_and_clear();
            println!("exported {} patches to {}", placed.len(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        #[cfg(feature = "render")]
        Command::Render { scene, out, width, height, time, lod_debug, compute_skinning, db } => {
            use crowdpatch::render::headless::{Headless, PreparedScene};
            check_output(&out, FileKind::Other, &[scene.as_path(), db.as_path()], false)?;
            let desc = crowdpatch::render::SceneDesc::load(&scene)?;
            let assets = open_assets(&db)?;
            let prepared = PreparedScene::new(&desc, &assets, time);
            let mut settings = prepared.settings.clone();
            settings.lod_debug |= lod_debug;
            let skinning = if compute_skinning {
                crowdpatch::render::Skinning::ComputePrepass
            } else {
                crowdpatch::render::Skinning::VertexShader
            };
            let mut h = Headless::new(&assets, &prepared.kits_in_use(), None, skinning, (width, height))?;
            let (img, stats) = h.shot(&assets, &prepared, &settings)?;
            if stats.compute_fallback {
                eprintln!(
                    "note: the skinned vertices of this frame exceed the GPU's buffer limit; the vertex shader skinned them"
                );
            }
            let mut png = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).context("encoding the PNG")?;
            write_atomic(&out, &png)?;
            let l = stats.per_level;
            println!(
                "rendered {} humans on {} — deformable {}/{}/{}/{}, rigid {}, impostor {} — {} draw calls (+{} shadow), {} cells visible, {} culled -> {}",
                l.iter().sum::<u32>(),
                h.ctx.adapter_summary(),
                l[0],
                l[1],
                l[2],
                l[3],
                l[4],
                l[5],
                stats.draw_calls,
                stats.shadow_draw_calls,
                stats.visible_cells,
                stats.culled_cells,
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        #[cfg(feature = "render")]
        Command::Report {
            what: Some(ReportKind::Render { width, height, counts, frames, compute_skinning, db, out, images }),
        } => report_render(width, height, counts, frames, compute_skinning, db, out, images),
        Command::Report { what: Some(ReportKind::Assets { db, out, json }) } => report_assets(db, out, json),
        Command::Report { what: Some(ReportKind::World { distance, out }) } => report_world(&data, distance, out),
        Command::Report { what: Some(ReportKind::Realism { seconds, patches, map, out, json }) } => {
            report_realism(data, seconds, patches, &map, out, json)
        }
        Command::Report { what: Some(ReportKind::Accuracy { template, patches, out, json }) } => {
            report_accuracy(&data, template, patches, out, json)
        }
        #[cfg(feature = "render")]
        Command::Report { what: Some(ReportKind::Street { from_json: true, out, fly_seconds, frames, .. }) } => {
            street_markdown_file(&out, fly_seconds, frames)
        }
        #[cfg(feature = "render")]
        Command::Report { what: Some(ReportKind::Street { db, out, fly_seconds, frames, no_window, .. }) } => {
            report_street(data, db, out, fly_seconds, frames, no_window)
        }
        Command::Report { what: None } => report_all(data),
        Command::Report { what: Some(ReportKind::Index { out }) } => {
            write_report_index(&out)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

#[cfg(feature = "render")]
#[allow(clippy::too_many_arguments)]
fn report_render(
    width: u32,
    height: u32,
    counts: Vec<u32>,
    frames: u32,
    compute_skinning: bool,
    db: PathBuf,
    out: PathBuf,
    images: Option<PathBuf>,
) -> Result<ExitCode> {
    use crowdpatch::render::report::{
        RenderReportOptions, attach_storage, render_markdown, render_panels, run_render_report,
    };
    // Each count is in 1..=1000000 (clap checked them); how many there are is checked here.
    if !(1..=16).contains(&counts.len()) {
        anyhow::bail!("--counts: {} crowd sizes given; give 1 to 16, e.g. --counts 200,2000,20000", counts.len());
    }
    let assets = open_assets(&db)?;
    let storage = assets_report(&AssetDb::open(&db)?).representations;
    let opts = RenderReportOptions {
        width,
        height,
        counts,
        frames,
        skinning: if compute_skinning {
            crowdpatch::render::Skinning::ComputePrepass
        } else {
            crowdpatch::render::Skinning::VertexShader
        },
        images,
        ..RenderReportOptions::default()
    };
    let started = std::time::Instant::now();
    let mut report = run_render_report(&assets, &opts, |what| {
        eprintln!("[{:6.1} s] {what}", started.elapsed().as_secs_f64());
    })?;
    attach_storage(&mut report, &storage);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let md = render_markdown(&report);
    write_atomic(&out.join("render.md"), md.as_bytes())?;
    write_atomic(&out.join("render.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    crowdpatch::report::plot_panels(&render_panels(&report), &out.join("render.png"))?;
    println!("{md}");
    Ok(ExitCode::SUCCESS)
}

fn report_assets(db: PathBuf, out: Option<PathBuf>, json: bool) -> Result<ExitCode> {
    if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let built = AssetDb::open_or_build(&db)?;
    // Reopened when just built, so the load time is always in the report.
    let mut report = if built.build_seconds > 0.0 {
        let build_seconds = built.build_seconds;
        let origin = built.origin.clone();
        drop(built);
        let mut r = assets_report(&AssetDb::open(&db)?);
        r.build_seconds = Some(build_seconds);
        r.origin = origin;
        r
    } else {
        assets_report(&built)
    };
    report.db_bytes = std::fs::metadata(&db).map(|m| m.len()).unwrap_or(report.db_bytes);
    let md = assets_markdown(&report);
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{md}");
    }
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let text = format!(
            "# Virtual humans: the book's Table 7.1 on our data\n\nMeasured by `crowdpatch report assets` on this machine, release build.\n\n{md}\n"
        );
        write_atomic(&dir.join("assets.md"), text.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}

fn report_world(data: &DataSet, distance: f64, out: PathBuf) -> Result<ExitCode> {
    let opts = WorldReportOptions { distance, ..WorldReportOptions::default() };
    eprintln!("flying {distance:.0} m for each of {} variant counts…", opts.variants.len());
    let (variants, views) = run_world_report(data, &opts)?;
    let md = world_markdown(&variants, &views, &opts);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let png = out.join("world.png");
    plot_panels(&world_panels(&variants, &views), &png)?;
    let text = format!(
        "# Worlds: what variety and view distance cost\n\nMeasured by `crowdpatch report world` on this machine, release build.\n\n{md}\n![world](world.png)\n"
    );
    write_atomic(&out.join("world.md"), text.as_bytes())?;
    println!("{md}");
    println!("wrote {} and {}", out.join("world.md").display(), png.display());
    Ok(ExitCode::SUCCESS)
}

fn report_realism(
    data: DataSet,
    seconds: f64,
    patches: usize,
    map: &Path,
    out: PathBuf,
    json: bool,
) -> Result<ExitCode> {
    use crowdpatch::report::{RealismOptions, city_row, library_row, realism_markdown, realism_panels, street_row};
    let opts = RealismOptions { seconds, patches, ..RealismOptions::default() };
    let data = std::sync::Arc::new(data);
    eprintln!("watching {patches} library patches, the street and a city for {seconds:.0} s each…");
    let rows = vec![
        library_row(&data, &opts).map_err(anyhow::Error::msg)?,
        street_row(&data, &opts).map_err(anyhow::Error::msg)?,
        city_row(&data, map, &opts)
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("the city of {}", map.display()))?,
    ];
    let md = realism_markdown(&rows, &opts);
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let png = out.join("realism.png");
    plot_panels(&realism_panels(&rows), &png)?;
    let text = format!(
        "# Realism: the walkers against real pedestrians\n\nMeasured by `crowdpatch report realism` on this machine, release build.\n\n{md}\n![realism](realism.png)\n"
    );
    write_atomic(&out.join("realism.md"), text.as_bytes())?;
    let value = serde_json::json!({ "rows": rows });
    let json_text = serde_json::to_string_pretty(&value)? + "\n";
    write_atomic(&out.join("realism.json"), json_text.as_bytes())?;
    if json {
        print!("{json_text}");
    } else {
        println!("{md}");
    }
    eprintln!("wrote {}, realism.json and {}", out.join("realism.md").display(), png.display());
    Ok(ExitCode::SUCCESS)
}

fn report_accuracy(data: &DataSet, template: String, patches: usize, out: PathBuf, json: bool) -> Result<ExitCode> {
    let opts = AccuracyOptions { template, patches, ..AccuracyOptions::default() };
    eprintln!(
        "measuring {} configurations × {} inputs against a reference at h = {} s…",
        opts.steps.len() * opts.caps.len(),
        opts.patches,
        opts.reference_step
    );
    let (rows, reference) = run_accuracy(data, &opts).map_err(anyhow::Error::msg)?;
    let mut md = accuracy_markdown(&rows, &reference, &opts);
    let mut crowd = Vec::new();
    for t in ["street", "street_dense", "crossing", "building", "plaza"] {
        crowd.push(crowd_statistics(data, t, patches, opts.seed, opts.period).map_err(anyhow::Error::msg)?);
    }
    if json {
        let value = serde_json::json!({ "rows": rows, "templates": crowd });
        println!("{}", serde_json::to_string_pretty(&value)?);
    }
    md.push('\n');
    md.push_str(&crowd_markdown(&crowd));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let png = out.join("accuracy.png");
    plot_accuracy(&rows, &png)?;
    let text = format!(
        "# Accuracy against time\n\nMeasured by `crowdpatch report accuracy` on this machine, release build, one thread.\n\n{md}\n![accuracy](accuracy.png)\n"
    );
    write_atomic(&out.join("accuracy.md"), text.as_bytes())?;
    if !json {
        println!("{md}");
    }
    eprintln!("wrote {} and {}", out.join("accuracy.md").display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `report street`: the window's scene measured (see `crowdpatch::app::street_report`).
#[cfg(feature = "render")]
fn report_street(
    data: DataSet,
    db: PathBuf,
    out: PathBuf,
    fly_seconds: f64,
    frames: u32,
    no_window: bool,
) -> Result<ExitCode> {
    use crowdpatch::app::street_report::{StreetReportOptions, run_street_report, street_markdown};
    let assets = open_assets(&db)?;
    let layout = street_layout(data, None, 1)?;
    let window = if no_window { None } else { Some(std::env::current_exe().context("locating this executable")?) };
    let opts = StreetReportOptions { fly_seconds, frames, window, db, ..StreetReportOptions::default() };
    let started = Instant::now();
    let report = run_street_report(&layout, &assets, &opts, |what| {
        eprintln!("[{:6.1} s] {what}", started.elapsed().as_secs_f64());
    })
    .map_err(anyhow::Error::msg)?;
    write_atomic(&out.join("street.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    write_street_markdown(&out, &street_markdown(&report, &opts))
}

/// `report street --from-json`: street.md again from street.json (no measurement).
#[cfg(feature = "render")]
fn street_markdown_file(out: &Path, fly_seconds: f64, frames: u32) -> Result<ExitCode> {
    use crowdpatch::app::street_report::{StreetReport, StreetReportOptions, street_markdown};
    let json = out.join("street.json");
    let text = std::fs::read_to_string(&json).with_context(|| format!("reading {}", json.display()))?;
    let report: StreetReport = serde_json::from_str(&text).with_context(|| format!("parsing {}", json.display()))?;
    let opts = StreetReportOptions { fly_seconds, frames, ..StreetReportOptions::default() };
    write_street_markdown(out, &street_markdown(&report, &opts))
}

#[cfg(feature = "render")]
fn write_street_markdown(out: &Path, md: &str) -> Result<ExitCode> {
    let text = format!(
        "# The endless street: frame rate and frame pacing\n\nMeasured by `crowdpatch report street` on this machine, release build.\n\n{md}"
    );
    write_atomic(&out.join("street.md"), text.as_bytes())?;
    println!("{md}");
    Ok(ExitCode::SUCCESS)
}

/// `report` alone: every measurement with its defaults, then `report/index.md`.
fn report_all(data: DataSet) -> Result<ExitCode> {
    let out = PathBuf::from("report");
    let started = Instant::now();
    let step = |what: &str| eprintln!("== [{:6.0} s] {what}", started.elapsed().as_secs_f64());
    step("accuracy: avoidance phase step (trajectory sampling) × iteration cap");
    report_accuracy(&data, "street".into(), 40, out.clone(), false)?;
    step("world: pattern variants and view distance");
    report_world(&data, 3000.0, out.clone())?;
    step("realism: the walkers against real pedestrians");
    let realism = crowdpatch::report::RealismOptions::default();
    report_realism(
        data.clone(),
        realism.seconds,
        realism.patches,
        Path::new("maps/blocks.geojson"),
        out.clone(),
        false,
    )?;
    #[cfg(feature = "render")]
    {
        let db = PathBuf::from("out/assets.db");
        step("assets: Table 7.1");
        report_assets(db.clone(), Some(out.clone()), false)?;
        step("render: LOD distances, representations, shadow quality, skinning");
        report_render(640, 360, vec![200, 2000, 20000], 2, false, db.clone(), out.clone(), None)?;
        step("street: the book's scene and frame pacing");
        report_street(data, db, out.clone(), 120.0, 20, false)?;
    }
    write_report_index(&out)?;
    println!("({:.0} s)", started.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}

/// Joins the reports in `out` (whichever exist) into `out/index.md`.
fn write_report_index(out: &Path) -> Result<()> {
    let sections: &[(&str, &str, Option<&str>)] = &[
        (
            "accuracy.md",
            "Crowd patches: collision avoidance step and iterations (the trajectories' sampling), against generation time",
            Some("accuracy.png"),
        ),
        ("world.md", "Worlds: pattern variety and view distance, against streaming cost", Some("world.png")),
        ("assets.md", "Virtual humans: Table 7.1 on our data", None),
        (
            "render.md",
            "Rendering: LOD distances, representations, shadow quality and skinning, against frame time",
            Some("render.png"),
        ),
        ("street.md", "The endless street: frame rate and frame pacing", None),
        ("runtime.md", "Runtime: the crowd-patch street against live ORCA", None),
        ("realism.md", "Realism: the walkers against real pedestrians", Some("realism.png")),
    ];
    let mut index = String::from(
        "# crowdpatch — every accuracy-against-time measurement\n\n\
         Written by `crowdpatch report` on this machine (release build); each section below is also a file of its \
         own, written by `crowdpatch report <kind>`. Timings are what this run measured; compare ratios within one \
         table, not across machines or runs (the software GPU shares the CPU's two cores). How to read each table \
         is said in the README (\"Reading the reports\").\n\n",
    );
    for (file, title, _) in sections {
        if out.join(file).exists() {
            index.push_str(&format!("* [{title}](#{})  ([{file}]({file}))\n", anchor(title)));
        }
    }
    for (file, title, png) in sections {
        let Ok(text) = std::fs::read_to_string(out.join(file)) else { continue };
        // Each file's own title gives way to the section's; its headings move one level down.
        let body: String = text
            .lines()
            .skip_while(|l| !l.starts_with("# "))
            .skip(1)
            .map(|l| if l.starts_with('#') { format!("#{l}\n") } else { format!("{l}\n") })
            .collect();
        index.push_str(&format!("\n## {title}\n{body}"));
        if let Some(png) = png
            && !body.contains(png)
        {
            index.push_str(&format!("\n![{file}]({png})\n"));
        }
    }
    write_atomic(&out.join("index.md"), index.as_bytes())?;
    println!("wrote {}", out.join("index.md").display());
    Ok(())
}

/// A GitHub-style heading anchor.
fn anchor(title: &str) -> String {
    title
        .to_lowercase()
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '-' {
                Some(c)
            } else if c == ' ' {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

/// Opens (or builds, with a note) the asset database.
#[cfg(feature = "render")]
fn open_assets(db: &Path) -> anyhow::Result<crowdpatch::crowd::asset_db::Assets> {
    if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    if !db.exists() {
        eprintln!("building the asset database {} (first use, about a minute)…", db.display());
    }
    Ok(AssetDb::open_or_build(db)?.assets)
}

/// Says so when there is no display, or when an output path of the window (screenshot,
/// frame times) would lose data, before a minute goes on the assets.
/// (--width and --height are in range: clap checked them.)
#[cfg(feature = "window")]
fn check_window(args: &WindowArgs) -> Result<()> {
    use crowdpatch::app::viewer::ViewerError;
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        return Err(ViewerError::NoDisplay("DISPLAY is not set".into()).into());
    }
    let inputs: Vec<&Path> = [args.assets.as_path()].into_iter().chain(args.script.as_deref()).collect();
    if args.screenshot_after.is_some() {
        check_output(&args.screenshot, FileKind::Other, &inputs, false)?;
    }
    if let Some(path) = &args.frames_json {
        check_output(path, FileKind::Other, &inputs, false)?;
    }
    Ok(())
}

/// Opens the endless street in a window (the assets are built on first use).
#[cfg(feature = "window")]
fn open_street_window(
    args: &WindowArgs,
    data: DataSet,
    recipe: Option<&Path>,
    seed: u64,
    threads: usize,
    library: Option<&Path>,
) -> Result<ExitCode> {
    use crowdpatch::app::world_scene::WorldScene;

    check_window(args)?;
    let assets = open_assets(&args.assets)?;
    let layout = street_layout(data, recipe, seed)?;
    let config = StreetConfig { view_ahead: 160.0, threads, wait_for_view: false, ..StreetConfig::default() };
    let library = patch_library(&layout, library, false)?;
    let scene = WorldScene::street(layout, library, config, 0.0, &assets)?;
    run_window(args, &assets, scene, "crowdpatch — the endless street", None)
}

/// Opens a city built from a map in a window: every cell's patch, the map's buildings, a
/// camera flying over the middle.
#[cfg(feature = "window")]
fn open_city_window(
    args: &WindowArgs,
    data: DataSet,
    map: &Path,
    opts: &MapOptions,
    boundary: Option<&Path>,
    seed: u64,
) -> Result<ExitCode> {
    use crowdpatch::app::camera::{CameraMode, CameraRig};
    use crowdpatch::app::world_scene::WorldScene;

    check_window(args)?;
    let assets = open_assets(&args.assets)?;
    let city_map = read_map(map, boundary, opts)?;
    let cells = partition(&city_map)?;
    let city_opts = CityOptions { seed, ..CityOptions::default() };
    let city = build_city_progress(&cells, &data, &city_opts, false)?;
    let behaviour = StreetRecipe::endless_street(&data)?.behaviour;
    let (lo, hi) =
        city_map.boundary.iter().fold((glam::DVec2::MAX, glam::DVec2::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let centre = (lo + hi) * 0.5;
    let size = (hi - lo).max_element().max(20.0);
    let start = CameraRig {
        mode: CameraMode::Fly,
        position: glam::DVec3::new(centre.x - 0.6 * size, 0.45 * size, -centre.y),
        yaw: 0.0,
        pitch: -0.55,
        ..CameraRig::default()
    };
    println!("{}: {} cells, {} buildings", map.display(), city.patches.len(), city_map.buildings.len());
    let scene = WorldScene::city(city.patches, city_map.buildings, city_opts.period, 0.0, &behaviour, &assets)?;
    run_window(args, &assets, scene, &format!("crowdpatch — {}", map.display()), Some(start))
}

/// Runs the window on `scene` and prints what it measured.
#[cfg(feature = "window")]
fn run_window(
    args: &WindowArgs,
    assets: &crowdpatch::crowd::asset_db::Assets,
    mut scene: crowdpatch::app::world_scene::WorldScene,
    title: &str,
    start: Option<crowdpatch::app::camera::CameraRig>,
) -> Result<ExitCode> {
    use crowdpatch::app::camera::CameraRig;
    use crowdpatch::app::script::FlyScript;
    use crowdpatch::app::settings::ViewerSettings;
    use crowdpatch::app::viewer::{self, ViewerOptions};
    use crowdpatch::app::world_scene::StepOptions;

    let script = args.script.as_deref().map(FlyScript::load).transpose()?;
    // Only a street counts late steps; a city's window has none to report.
    let is_street = scene.street_world().is_some();
    // The first view (patches generated on the workers) behind a progress line.
    let spinner = ProgressBar::new_spinner().with_message("generating the first view…");
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let eye = start.as_ref().map_or(CameraRig::default().position, |r| r.position);
    let first = ViewerSettings::default();
    scene.step(eye, 0.0, 0.0, &first.effects, StepOptions { density: 1.0, view: None }, assets)?;
    spinner.finish_and_clear();
    let settings_path =
        if args.no_settings { None } else { Some(args.settings.clone().unwrap_or_else(ViewerSettings::default_path)) };
    let options = ViewerOptions {
        width: args.width,
        height: args.height,
        settings_path,
        script,
        screenshot_after: args.screenshot_after,
        screenshot: args.screenshot.clone(),
        exit: args.exit,
        lod_debug: args.lod_debug_colours,
        start_time: 0.0,
        title: title.into(),
        start,
        effects: args.effects.as_deref().map(crowdpatch::render::effects::Effects::load).transpose()?,
    };
    let report = viewer::run(options, assets, scene)?;
    let mut sorted = report.frame_ms.clone();
    sorted.sort_by(f64::total_cmp);
    // What was not measured (no frame interval, no street) prints "—", never 0. `report
    // street` reads this line: keep "N late street steps" (or "— late street steps") in it.
    let ms = |p: f64| {
        if sorted.is_empty() {
            "—".to_string()
        } else {
            format!("{:.1}", crowdpatch::stats::quantile_sorted(&sorted, p))
        }
    };
    let median = (!sorted.is_empty()).then(|| crowdpatch::stats::quantile_sorted(&sorted, 0.5));
    let fps = median.filter(|&m| m > 0.0).map_or_else(|| "—".to_string(), |m| format!("{:.1}", 1e3 / m));
    let late = if is_street { report.late_steps.to_string() } else { "—".to_string() };
    let l = &report.last.per_level;
    println!(
        "{} frames at {}×{} on {}: median {} ms ({fps} fps), p99 {} ms, worst {} ms; {late} late street steps",
        report.frames,
        report.size.0,
        report.size.1,
        report.adapter,
        ms(0.5),
        ms(0.99),
        ms(1.0),
    );
    println!(
        "last frame: {} humans drawn (deformable {}, rigid {}, impostor {}), {} patches visible, {} draw calls + {} shadow draws",
        l.iter().sum::<u32>(),
        l[..4].iter().sum::<u32>(),
        l[4],
        l[5],
        report.last.visible_cells,
        report.last.draw_calls,
        report.last.shadow_draw_calls
    );
    if let Some(path) = &args.frames_json {
        write_atomic(path, serde_json::to_string(&report.frame_ms)?.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The error and its causes on one line, each said once: a typed error usually quotes its
/// source already (and its path), and anyhow would print it again.
fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    // One line, whatever a file put into a name (`"a\nb"`) or a library quoted: control
    // characters are shown escaped.
    crowdpatch::text::one_line(&line)
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_line(&e));
            ExitCode::from(2)
        }
    }
}
