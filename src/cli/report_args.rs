//! The flags of `crowdpatch report <kind>`.

use std::path::PathBuf;

use clap::Subcommand;

use super::flag_parsers::{f64_in, whole};
use crate::limits::flags;

/// What `crowdpatch report` measures.
#[derive(Subcommand)]
pub enum ReportKind {
    /// Rendering accuracy against time on this machine's GPU: all deformable / rigid /
    /// impostor and the LOD mix over a sweep of distances for 200, 2,000, 20,000 humans (GPU
    /// timestamps, PSNR and silhouette IoU against all-deformable), shadow-map size × PCF
    /// samples, and Table 7.1's "max displayable at 30 Hz".
    #[cfg(feature = "render")]
    Render(ReportRenderArgs),
    /// Are the walkers believable? Path straightness (8 s and 30 s windows), speed, nearest
    /// neighbours and groups of library patches, the street and a city, next to real
    /// pedestrians' figures.
    Realism(ReportRealismArgs),
    /// Sweep the phase-grid step and the iteration cap of collision avoidance.
    Accuracy(ReportAccuracyArgs),
    /// The book's Table 7.1 measured on our virtual humans: storage per second of animation
    /// and frequency per representation, triangles per LOD, the asset database's size and
    /// load time. Builds the database on first use.
    Assets(ReportAssetsArgs),
    /// The endless street as the window draws it: fps of the book's scene (≈ 500 visible
    /// patches, 750 walkers) at 1280×720 and 640×360, headless and in the window under Xvfb,
    /// and frame pacing over a scripted 2-minute fly-through at 30 m/s.
    #[cfg(feature = "render")]
    Street(ReportStreetArgs),
    /// Join the reports already in OUT into OUT/index.md (what `report` does last).
    Index(ReportIndexArgs),
    /// Pattern variants against library reuse and generation time; view distance against
    /// the cost of a streaming step.
    World(ReportWorldArgs),
    /// The city at scale: made-up districts of 50 to 5,000 buildings read, partitioned,
    /// streamed (first view, a walk) and, within a built city's limits, built offline; cells
    /// per second and memory.
    CityScale(ReportCityScaleArgs),
}

/// Options of `report city-scale`.
#[derive(clap::Args)]
pub struct ReportCityScaleArgs {
    /// Folder for city-scale.md.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Print the rows as JSON too.
    #[arg(long)]
    pub json: bool,
}

/// Options of `Report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// What to measure (none: everything).
    #[command(subcommand)]
    pub what: Option<ReportKind>,
}

#[cfg(feature = "render")]
/// Options of `report render`.
#[derive(clap::Args)]
pub struct ReportRenderArgs {
    /// Image size in pixels, 16..=8192.
    #[arg(long, default_value_t = 640, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub width: u32,
    /// Image height in pixels, 16..=8192.
    #[arg(long, default_value_t = 360, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub height: u32,
    /// Crowd sizes, comma-separated, 1 to 16 of them, each 1..=1000000.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "200,2000,20000",
        allow_negative_numbers = true,
        value_parser = whole::<u32>(&flags::CROWD_SIZE)
    )]
    pub counts: Vec<u32>,
    /// Timed frames per configuration, 1..=1000. Times are medians from 5 frames on; with
    /// fewer, the report gives (and says it gives) their mean.
    #[arg(long, default_value_t = 2, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::FRAMES))]
    pub frames: u32,
    /// Skin in a compute pre-pass instead of the vertex shader.
    #[arg(long)]
    pub compute_skinning: bool,
    /// The asset database (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub db: PathBuf,
    /// Folder for render.md, render.json and render.png.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Also save every measured frame as a PNG in this folder.
    #[arg(long)]
    pub images: Option<PathBuf>,
}

/// Options of `report realism`.
#[derive(clap::Args)]
pub struct ReportRealismArgs {
    /// Seconds each source is watched (after a 30 s warm-up), 10–3600.
    #[arg(long, default_value_t = 180.0, allow_negative_numbers = true, value_parser = f64_in(&flags::WATCH))]
    pub seconds: f64,
    /// Street library patches generated for the library source, 1–1000.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::REPORT_PATCHES))]
    pub patches: usize,
    /// The map the city source is built from (GeoJSON).
    #[arg(long, default_value = "maps/blocks.geojson")]
    pub map: PathBuf,
    /// Folder for realism.md, realism.json and realism.png.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Print the rows as one JSON object (`{"rows": [...]}`) instead of markdown.
    #[arg(long)]
    pub json: bool,
}

/// Options of `report accuracy`.
#[derive(clap::Args)]
pub struct ReportAccuracyArgs {
    /// The template whose patches are solved.
    #[arg(long, default_value = "street")]
    pub template: String,
    /// Inputs drawn per row (and per template in the generation table), 1–1000.
    #[arg(long, default_value_t = 40, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::REPORT_PATCHES))]
    pub patches: usize,
    /// Folder for accuracy.md and accuracy.png.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Print the sweep's rows as one JSON object (`{"rows": [...]}`) instead of markdown.
    #[arg(long)]
    pub json: bool,
}

/// Options of `report assets`.
#[derive(clap::Args)]
pub struct ReportAssetsArgs {
    /// The asset database (built here if missing, rebuilt if outdated or corrupt).
    #[arg(long, default_value = "out/assets.db")]
    pub db: PathBuf,
    /// Write assets.md here too.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[cfg(feature = "render")]
/// Options of `report street`.
#[derive(clap::Args)]
pub struct ReportStreetArgs {
    /// The asset database (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub db: PathBuf,
    /// Folder for street.md and street.json.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Seconds of the fly-through, 1..=3600.
    #[arg(
        long,
        default_value_t = 120.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::FLY_SECONDS)
    )]
    pub fly_seconds: f64,
    /// Measured headless frames per size, 1..=1000 (medians from 5 frames on; with fewer,
    /// their mean, and the report says so).
    #[arg(long, default_value_t = 20, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::FRAMES))]
    pub frames: u32,
    /// Skip the runs of the real window under xvfb-run.
    #[arg(long)]
    pub no_window: bool,
    /// Measure nothing: write street.md again from the measurements in OUT/street.json.
    #[arg(long)]
    pub from_json: bool,
}

/// Options of `report index`.
#[derive(clap::Args)]
pub struct ReportIndexArgs {
    /// Folder holding the reports (`index.md` written there).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
}

/// Options of `report world`.
#[derive(clap::Args)]
pub struct ReportWorldArgs {
    /// Metres flown per variant count, 100..=1000000.
    #[arg(
        long,
        default_value_t = 3000.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::WORLD_DISTANCE)
    )]
    pub distance: f64,
    /// Folder for world.md and world.png.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
}
