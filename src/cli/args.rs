//! The command line's arguments: every subcommand and its flags (clap derive; `report`'s
//! kinds in `report_args`, the range-checked parsers in `flag_parsers`). Parsing only; what
//! each command does is in `library_commands`, `world_commands`, `reports` and `window`.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use super::flag_parsers::{f64_in, whole};
use super::report_args::ReportArgs;
use crate::library::ShardSpec;
use crate::limits::flags;
use crate::world::RecordingFormat;

/// The command line: global options, and a command (none: the endless street in a window).
#[derive(Parser)]
#[command(name = "crowdpatch", version, about = "Crowd patches: periodic crowds for infinite worlds")]
pub struct Cli {
    /// Read patterns/ and templates/ from this folder instead of the embedded defaults.
    #[arg(long, global = true)]
    pub data: Option<PathBuf>,
    /// The window's options, when no command is given.
    #[cfg(feature = "window")]
    #[command(flatten)]
    pub window: WindowArgs,
    /// No command: open the endless street in a window (as `crowdpatch street`).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Options of the window (with no command, or `street` without `--headless`).
#[cfg(feature = "window")]
#[derive(clap::Args, Clone, Debug)]
pub struct WindowArgs {
    /// Window size in pixels, 16..=8192.
    #[arg(long, default_value_t = 1280, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub width: u32,
    /// Window height in pixels, 16..=8192.
    #[arg(long, default_value_t = 720, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub height: u32,
    /// Render this many frames (1..=1000000), then write `--screenshot`.
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::SCREENSHOT_AFTER))]
    pub screenshot_after: Option<u32>,
    /// Where `--screenshot-after` writes its PNG.
    #[arg(long, default_value = "screenshot.png")]
    pub screenshot: PathBuf,
    /// Close the window after the screenshot (or at the end of `--script`).
    #[arg(long)]
    pub exit: bool,
    /// A fly-through (RON, see templates/scripts/) instead of the keyboard and mouse.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Where the viewer's settings persist (default: ~/.config/crowdpatch/viewer.ron).
    #[arg(long)]
    pub settings: Option<PathBuf>,
    /// Neither read nor write the settings file (a run from the defaults).
    #[arg(long)]
    pub no_settings: bool,
    /// Force the LOD debug colouring (book Fig. 7.5).
    #[arg(long)]
    pub lod_debug_colours: bool,
    /// The effects the scene calls for (RON, e.g. templates/effects/street.ron); they replace
    /// the saved ones for this run.
    #[arg(long)]
    pub effects: Option<PathBuf>,
    /// Write every frame interval (ms) as JSON here when the window closes.
    #[arg(long)]
    pub frames_json: Option<PathBuf>,
    /// The asset database (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub assets: PathBuf,
    /// Each human template's share of the people, by name: `man=2,woman=2,child=1,dancer=1`
    /// (an imported template too; a bare name is a share of 1; shares 0–1000; templates not
    /// named get nobody). Default: every template alike.
    #[arg(long)]
    pub mix: Option<String>,
}

/// The commands.
#[derive(Subcommand)]
pub enum Command {
    /// Bake, verify and draw a small demo library: the whole pipeline, no set-up.
    Demo(DemoArgs),
    /// Generate a patch library offline (parallel, deterministic, resumable).
    Bake(BakeArgs),
    /// Join the shard files of one `bake --shard I/N` into the library a single bake writes.
    Merge(MergeArgs),
    /// Re-verify every patch of a library; exits non-zero on any violation.
    Verify(VerifyArgs),
    /// Describe one patch and draw it as SVG (like the book's Fig. 7.11), or list the ids;
    /// exits non-zero on a patch that is damaged or not fit to use.
    Inspect(InspectArgs),
    /// Export patches as JSON (schema `crowdpatch-export` v1, see the README).
    Export(ExportArgs),
    /// Walk the endless street. `--headless` runs it without a window and reports the
    /// streaming and population counters.
    Street(StreetArgs),
    /// Build a city top-down from building footprints (GeoJSON): the free space cut into
    /// convex cells, every cell a patch, written to one file.
    City(CityArgs),
    /// Export a placed world (patches with origins, and their links) as JSON.
    ExportWorld(ExportWorldArgs),
    /// Export a library's patches, a street stretch or a city as glTF 2.0 (GLB): the ground,
    /// static objects, and every walker and endogenous person as a skinned human of the asset
    /// database (or as an animated marker with `--points`); or one human template as a rigged
    /// character (`--template`).
    ExportGltf(ExportGltfArgs),
    /// Import a skinned glTF character (GLB) as a human template of the asset database: its
    /// joints mapped onto the project's rig, four LODs, appearance sets from its materials;
    /// the crowd then walks with it like the built-in templates.
    ImportHuman(ImportHumanArgs),
    /// Render a scene file headless into a PNG (the three-LOD renderer with shadows; needs a
    /// GPU adapter — Mesa's lavapipe will do).
    #[cfg(feature = "render")]
    Render(RenderArgs),
    /// Measure accuracy against time. With no kind: every measurement (accuracy, world,
    /// city-scale, realism, assets, render, street), then `report/index.md` joining them.
    Report(ReportArgs),
}

/// Options of `Demo`.
#[derive(clap::Args)]
pub struct DemoArgs {
    /// Folder for demo.db, the SVG drawings and the export.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Patches per template, 1..=1000.
    #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = whole::<u64>(&flags::DEMO_COUNT))]
    pub count: u64,
}

/// Options of `Bake`.
#[derive(clap::Args)]
pub struct BakeArgs {
    /// The template to bake (`street`, `crossing`, `building`, `plaza`, …).
    #[arg(long)]
    pub template: String,
    /// Patches in the library, 1..=1000000.
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<u64>(&flags::BAKE_COUNT))]
    pub count: u64,
    /// Any 64-bit seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The library file to write (resumed if it holds part of this bake).
    #[arg(long)]
    pub out: PathBuf,
    /// Period π in seconds, 2..=60 (the book's is 10).
    #[arg(
        long,
        default_value_t = 10.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::PERIOD)
    )]
    pub period: f64,
    /// Worker threads, 0..=256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::THREADS))]
    pub threads: usize,
    /// Phase-grid step of the collision avoidance, seconds, 0.01..=0.5 (rounded so that it
    /// divides the period).
    #[arg(
        long,
        default_value_t = 0.1,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::STEP)
    )]
    pub step: f64,
    /// Bake only shard I of N (e.g. 0/4): the ids ⌊count·I/N⌋ .. ⌊count·(I+1)/N⌋, exactly
    /// as a single bake makes them; join the N files with `crowdpatch merge`.
    #[arg(long)]
    pub shard: Option<ShardSpec>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Options of `Merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The N shard files, in any order.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// The library file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Options of `Verify`.
#[derive(clap::Args)]
pub struct VerifyArgs {
    /// The library file to verify.
    pub library: PathBuf,
    /// Print every violation, not only the first of each patch.
    #[arg(long)]
    pub all: bool,
}

/// Options of `Inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    /// The library file.
    pub library: PathBuf,
    /// The patch to describe.
    #[arg(long, required_unless_present = "list", conflicts_with = "list")]
    pub patch: Option<u64>,
    /// List every stored patch: id, template, walkers present and library key.
    #[arg(long)]
    pub list: bool,
    /// Draw the patch as SVG into this file.
    #[arg(long, requires = "patch")]
    pub svg: Option<PathBuf>,
}

/// Options of `Export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// The library file to export.
    pub library: PathBuf,
    /// The file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Sampling step of trajectories, seconds, 0.001..=60.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = f64_in(&flags::SAMPLE_DT))]
    pub sample_dt: f64,
    /// Export only these patch ids (default: all).
    #[arg(long)]
    pub patch: Vec<u64>,
    /// What to write: `json`, the export schema; or a trajectory file, frame by frame every
    /// `--sample-dt` seconds: `csv` (frame,id,x,y,vx,vy, the layout of the ETH/UCY
    /// pedestrian recordings) or `jsonl` (one JSON object per frame).
    #[arg(long, value_enum, default_value_t = ExportFormat::Json)]
    pub format: ExportFormat,
    /// Recorded time of a `csv` or `jsonl` file, seconds, 0..=3600 (default: one period).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::RECORDED))]
    pub seconds: Option<f64>,
}

/// Options of `Street`.
#[derive(clap::Args)]
pub struct StreetArgs {
    /// The window's options (without `--headless` / `--out`).
    #[cfg(feature = "window")]
    #[command(flatten)]
    pub window: WindowArgs,
    /// Run without a window (the only mode until the renderer lands).
    #[arg(long)]
    pub headless: bool,
    /// Simulated seconds, 0..=86400.
    #[arg(
        long,
        default_value_t = 60.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::STREET_DURATION)
    )]
    pub duration: f64,
    /// Camera speed along the street, m/s, -1000..=1000 (1.5 walking, 30 flying; negative:
    /// westward).
    #[arg(
        long,
        default_value_t = 1.5,
        allow_hyphen_values = true,
        value_parser = f64_in(&flags::CAMERA_SPEED)
    )]
    pub camera_speed: f64,
    /// World seed (any 64-bit number).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Metres of street in view ahead of the camera, 8..=10000.
    #[arg(
        long,
        default_value_t = 320.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::VIEW_DISTANCE)
    )]
    pub view_distance: f64,
    /// Worker threads generating patches, 0..=256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::THREADS))]
    pub threads: usize,
    /// A world recipe (default: the shipped templates/worlds/endless_street.ron).
    #[arg(long)]
    pub recipe: Option<PathBuf>,
    /// Run as fast as possible instead of pacing 60 steps to a real second (generation
    /// then falls behind by design: not-ready steps are expected).
    #[arg(long)]
    pub fast: bool,
    /// Keep the street's patches in this file between runs (the window's and the
    /// headless runs'): a warm start reads them instead of generating them. A file of
    /// another world, data set or build, or a damaged one, is rebuilt. Default: a file per
    /// world in the user's cache folder (`$XDG_CACHE_HOME/crowdpatch/`, else
    /// `~/.cache/crowdpatch/`).
    #[arg(long, conflicts_with = "no_library")]
    pub library: Option<PathBuf>,
    /// Keep the patches in memory only: generate every one, read and write no file.
    #[arg(long)]
    pub no_library: bool,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Options of `City`.
#[derive(clap::Args)]
pub struct CityArgs {
    /// The window's options (without `--headless` / `--out`).
    #[cfg(feature = "window")]
    #[command(flatten)]
    pub window: WindowArgs,
    /// Building footprints: RFC 7946 GeoJSON, Polygon and MultiPolygon, WGS84 lon/lat.
    #[arg(long)]
    pub map: PathBuf,
    /// The city file to write (replaced atomically). Without it the city opens in a window.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The city's boundary polygon (GeoJSON); default: the buildings' bounding box plus
    /// `--margin`.
    #[arg(long)]
    pub boundary: Option<PathBuf>,
    /// Coordinates are already projected, in metres.
    #[arg(long)]
    pub metres: bool,
    /// Margin around the buildings when no boundary is given, metres, 0..=10000.
    #[arg(
        long,
        default_value_t = 20.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::MARGIN)
    )]
    pub margin: f64,
    /// World seed (any 64-bit number).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// SVG drawing of the cells and trajectories (default: OUT with .svg).
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Print the city's summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Replace `--out` or `--svg` even if it is a crowdpatch database of another kind (a
    /// patch library, an asset database).
    #[arg(long)]
    pub force: bool,
}

/// Options of `ExportWorld`.
#[derive(clap::Args)]
pub struct ExportWorldArgs {
    /// The street stretch or city to export.
    #[command(flatten)]
    pub source: WorldSource,
    /// The file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Sampling step of trajectories, seconds, 0.001..=60.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = f64_in(&flags::SAMPLE_DT))]
    pub sample_dt: f64,
    /// What to write: `json`, the export schema; or a trajectory file, frame by frame every
    /// `--sample-dt` seconds: `csv` (frame,id,x,y,vx,vy, the layout of the ETH/UCY
    /// pedestrian recordings) or `jsonl` (one JSON object per frame).
    #[arg(long, value_enum, default_value_t = ExportFormat::Json)]
    pub format: ExportFormat,
    /// Recorded time of a `csv` or `jsonl` file, seconds, 0..=3600 (default: one period).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::RECORDED))]
    pub seconds: Option<f64>,
}

/// Options of `ImportHuman`.
#[derive(clap::Args)]
pub struct ImportHumanArgs {
    /// The character: a GLB with one skin (Blender: File → Export → glTF Binary).
    pub file: PathBuf,
    /// The template's name (default: the file's name).
    #[arg(long)]
    pub name: Option<String>,
    /// The built-in template whose rig places the joints the file lacks (fingers, jaw, eyes).
    #[arg(long, value_enum, default_value_t = KindArg::Man)]
    pub kind: KindArg,
    /// A RON file mapping the file's joint names onto the project's (`(joints: {"Hips":
    /// "pelvis", …})`); default: the project's own names and Mixamo's.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// The asset database (built on first use; rebuilt with the character).
    #[arg(long, default_value = "out/assets.db")]
    pub db: PathBuf,
}

/// The built-in kinds, on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum KindArg {
    /// The man's rig.
    Man,
    /// The woman's rig.
    Woman,
    /// The child's rig.
    Child,
}

/// Options of `ExportGltf`.
#[derive(clap::Args)]
pub struct ExportGltfArgs {
    /// Export the patches of this library, side by side (see `--patch`).
    #[arg(long, conflicts_with_all = ["street", "city"])]
    pub library: Option<PathBuf>,
    /// With `--library`: only these patch ids (default: all).
    #[arg(long, requires = "library")]
    pub patch: Vec<u64>,
    /// The street stretch or city to export (or `--library`).
    #[command(flatten)]
    pub source: WorldSource,
    /// Walkers and endogenous people as animated markers (default: skinned humans of the asset
    /// database, as the renderer draws them).
    #[arg(long)]
    pub points: bool,
    /// Export this human template of the asset database (`man`, `woman`, `child`, …) as a
    /// rigged character: its skinned mesh, skeleton and every skeletal clip as an animation.
    #[arg(long, conflicts_with_all = ["library", "street", "city", "points", "sample_dt", "seconds"])]
    pub template: Option<String>,
    /// The skinned humans' level of detail, 0 (finest) to 3 (default: 0 for `--template`, 2
    /// for a crowd).
    #[arg(long, conflicts_with = "points")]
    pub lod: Option<usize>,
    /// With `--template`: the appearance set whose colours the vertices carry (0: the first).
    #[arg(long, default_value_t = 0, requires = "template")]
    pub appearance: usize,
    /// The asset database of the skinned humans (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub db: PathBuf,
    /// The GLB file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Time between animation keyframes, seconds, 0.001..=60.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = f64_in(&flags::SAMPLE_DT))]
    pub sample_dt: f64,
    /// Animated time, seconds, 0..=3600 (default: one period).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::RECORDED))]
    pub seconds: Option<f64>,
}

#[cfg(feature = "render")]
/// Options of `Render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// Scene file (RON), e.g. templates/scenes/three_lods.ron.
    #[arg(long)]
    pub scene: PathBuf,
    /// The PNG file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Image size in pixels, 16..=8192.
    #[arg(long, default_value_t = 1280, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub width: u32,
    /// Image height in pixels, 16..=8192.
    #[arg(long, default_value_t = 720, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub height: u32,
    /// Animation clock, seconds, 0..=86400 (default: the scene's).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::ANIMATION_CLOCK))]
    pub time: Option<f64>,
    /// Colour humans by LOD (book Fig. 7.5: deformable blue, rigid red, impostor green).
    #[arg(long)]
    pub lod_debug: bool,
    /// Skin deformable meshes in a compute pre-pass instead of the vertex shader.
    #[arg(long)]
    pub compute_skinning: bool,
    /// The asset database (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub db: PathBuf,
}

/// Where `export-world` and `export-gltf` take their world from.
#[derive(clap::Args, Clone, Debug)]
pub struct WorldSource {
    /// Export a stretch of the endless street.
    #[arg(long, requires_all = ["from", "to"], conflicts_with = "city")]
    pub street: bool,
    /// West end of the stretch, metres, -1000000..=1000000.
    #[arg(long, allow_hyphen_values = true, value_parser = f64_in(&flags::STREET_X))]
    pub from: Option<f64>,
    /// East end of the stretch, metres, -1000000..=1000000, at most 20000 m east of `--from`.
    #[arg(long, allow_hyphen_values = true, value_parser = f64_in(&flags::STREET_X))]
    pub to: Option<f64>,
    /// Export a city built by `crowdpatch city`.
    #[arg(long)]
    pub city: Option<PathBuf>,
    /// World seed of the street (any 64-bit number).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads, 0..=256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::THREADS))]
    pub threads: usize,
    /// A world recipe (default: the shipped templates/worlds/endless_street.ron).
    #[arg(long)]
    pub recipe: Option<PathBuf>,
}

/// What `export` and `export-world` write.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// The export schema.
    Json,
    /// A CSV row per walker and frame: frame,id,x,y,vx,vy.
    Csv,
    /// One JSON object per frame.
    Jsonl,
}

impl ExportFormat {
    /// The trajectory-file format, `None` for the export schema.
    pub fn recording(self) -> Option<RecordingFormat> {
        match self {
            Self::Json => None,
            Self::Csv => Some(RecordingFormat::Csv),
            Self::Jsonl => Some(RecordingFormat::Jsonl),
        }
    }
}
