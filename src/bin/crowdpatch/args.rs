//! The command line's arguments: every subcommand, flag and range (clap derive). Parsing
//! only; what each command does is in `commands`, `reports` and `window`.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crowdpatch::library::ShardSpec;
use crowdpatch::limits::{FlagRange, flags};
use crowdpatch::world::RecordingFormat;

#[derive(Parser)]
#[command(name = "crowdpatch", version, about = "Crowd patches: periodic crowds for infinite worlds")]
pub(crate) struct Cli {
    /// Read patterns/ and templates/ from this folder instead of the embedded defaults.
    #[arg(long, global = true)]
    pub(crate) data: Option<PathBuf>,
    #[cfg(feature = "window")]
    #[command(flatten)]
    pub(crate) window: WindowArgs,
    /// No command: open the endless street in a window (as `crowdpatch street`).
    #[command(subcommand)]
    pub(crate) command: Option<Command>,
}

/// Options of the window (with no command, or `street` without `--headless`).
#[cfg(feature = "window")]
#[derive(clap::Args, Clone, Debug)]
pub(crate) struct WindowArgs {
    /// Window size in pixels, 16..=8192.
    #[arg(long, default_value_t = 1280, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub(crate) width: u32,
    #[arg(long, default_value_t = 720, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub(crate) height: u32,
    /// Render this many frames (1..=1000000), then write `--screenshot`.
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::SCREENSHOT_AFTER))]
    pub(crate) screenshot_after: Option<u32>,
    /// Where `--screenshot-after` writes its PNG.
    #[arg(long, default_value = "screenshot.png")]
    pub(crate) screenshot: PathBuf,
    /// Close the window after the screenshot (or at the end of `--script`).
    #[arg(long)]
    pub(crate) exit: bool,
    /// A fly-through (RON, see templates/scripts/) instead of the keyboard and mouse.
    #[arg(long)]
    pub(crate) script: Option<PathBuf>,
    /// Where the viewer's settings persist (default: ~/.config/crowdpatch/viewer.ron).
    #[arg(long)]
    pub(crate) settings: Option<PathBuf>,
    /// Neither read nor write the settings file (a run from the defaults).
    #[arg(long)]
    pub(crate) no_settings: bool,
    /// Force the LOD debug colouring (book Fig. 7.5).
    #[arg(long)]
    pub(crate) lod_debug_colours: bool,
    /// The effects the scene calls for (RON, e.g. templates/effects/street.ron); they replace
    /// the saved ones for this run.
    #[arg(long)]
    pub(crate) effects: Option<PathBuf>,
    /// Write every frame interval (ms) as JSON here when the window closes.
    #[arg(long)]
    pub(crate) frames_json: Option<PathBuf>,
    /// The asset database (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub(crate) assets: PathBuf,
    /// Each human template's share of the people, by name: `man=2,woman=2,child=1,dancer=1`
    /// (an imported template too; a bare name is a share of 1; shares 0–1000; templates not
    /// named get nobody). Default: every template alike.
    #[arg(long)]
    pub(crate) mix: Option<String>,
}

#[derive(Subcommand)]
pub(crate) enum Command {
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
    /// realism, assets, render, street), then `report/index.md` joining their tables and plots.
    Report(ReportArgs),
}

#[derive(Subcommand)]
pub(crate) enum ReportKind {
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

// Options of `report city-scale`.
#[derive(clap::Args)]
pub(crate) struct ReportCityScaleArgs {
    /// Folder for city-scale.md.
    #[arg(long, default_value = "report")]
    pub(crate) out: PathBuf,
    /// Print the rows as JSON too.
    #[arg(long)]
    pub(crate) json: bool,
}

// Options of `Demo`.
#[derive(clap::Args)]
pub(crate) struct DemoArgs {
    /// Folder for demo.db, the SVG drawings and the export.
    #[arg(long, default_value = "out/demo")]
    pub(crate) out: PathBuf,
    /// Patches per template, 1..=1000.
    #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = whole::<u64>(&flags::DEMO_COUNT))]
    pub(crate) count: u64,
}

// Options of `Bake`.
#[derive(clap::Args)]
pub(crate) struct BakeArgs {
    #[arg(long)]
    pub(crate) template: String,
    /// Patches in the library, 1..=1000000.
    #[arg(long, allow_negative_numbers = true, value_parser = whole::<u64>(&flags::BAKE_COUNT))]
    pub(crate) count: u64,
    /// Any 64-bit seed.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Period π in seconds, 2..=60 (the book's is 10).
    #[arg(
        long,
        default_value_t = 10.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::PERIOD)
    )]
    pub(crate) period: f64,
    /// Worker threads, 0..=256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::THREADS))]
    pub(crate) threads: usize,
    /// Phase-grid step of the collision avoidance, seconds, 0.01..=0.5 (rounded so that it
    /// divides the period).
    #[arg(
        long,
        default_value_t = 0.1,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::STEP)
    )]
    pub(crate) step: f64,
    /// Bake only shard I of N (e.g. 0/4): the ids ⌊count·I/N⌋ .. ⌊count·(I+1)/N⌋, exactly
    /// as a single bake makes them; join the N files with `crowdpatch merge`.
    #[arg(long)]
    pub(crate) shard: Option<ShardSpec>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

// Options of `Merge`.
#[derive(clap::Args)]
pub(crate) struct MergeArgs {
    /// The N shard files, in any order.
    #[arg(required = true)]
    pub(crate) shards: Vec<PathBuf>,
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

// Options of `Verify`.
#[derive(clap::Args)]
pub(crate) struct VerifyArgs {
    pub(crate) library: PathBuf,
    /// Print every violation, not only the first of each patch.
    #[arg(long)]
    pub(crate) all: bool,
}

// Options of `Inspect`.
#[derive(clap::Args)]
pub(crate) struct InspectArgs {
    pub(crate) library: PathBuf,
    /// The patch to describe.
    #[arg(long, required_unless_present = "list", conflicts_with = "list")]
    pub(crate) patch: Option<u64>,
    /// List every stored patch: id, template, walkers present and library key.
    #[arg(long)]
    pub(crate) list: bool,
    #[arg(long, requires = "patch")]
    pub(crate) svg: Option<PathBuf>,
}

// Options of `Export`.
#[derive(clap::Args)]
pub(crate) struct ExportArgs {
    pub(crate) library: PathBuf,
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Sampling step of trajectories, seconds, 0.001..=60.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = f64_in(&flags::SAMPLE_DT))]
    pub(crate) sample_dt: f64,
    /// Export only these patch ids (default: all).
    #[arg(long)]
    pub(crate) patch: Vec<u64>,
    /// What to write: `json`, the export schema; or a trajectory file, frame by frame every
    /// `--sample-dt` seconds: `csv` (frame,id,x,y,vx,vy, the layout of the ETH/UCY
    /// pedestrian recordings) or `jsonl` (one JSON object per frame).
    #[arg(long, value_enum, default_value_t = ExportFormat::Json)]
    pub(crate) format: ExportFormat,
    /// Recorded time of a `csv` or `jsonl` file, seconds, 0..=3600 (default: one period).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::RECORDED))]
    pub(crate) seconds: Option<f64>,
}

// Options of `Street`.
#[derive(clap::Args)]
pub(crate) struct StreetArgs {
    /// The window's options (without `--headless` / `--out`).
    #[cfg(feature = "window")]
    #[command(flatten)]
    pub(crate) window: WindowArgs,
    /// Run without a window (the only mode until the renderer lands).
    #[arg(long)]
    pub(crate) headless: bool,
    /// Simulated seconds, 0..=86400.
    #[arg(
        long,
        default_value_t = 60.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::STREET_DURATION)
    )]
    pub(crate) duration: f64,
    /// Camera speed along the street, m/s, -1000..=1000 (1.5 walking, 30 flying; negative:
    /// westward).
    #[arg(
        long,
        default_value_t = 1.5,
        allow_hyphen_values = true,
        value_parser = f64_in(&flags::CAMERA_SPEED)
    )]
    pub(crate) camera_speed: f64,
    /// World seed (any 64-bit number).
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Metres of street in view ahead of the camera, 8..=10000.
    #[arg(
        long,
        default_value_t = 320.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::VIEW_DISTANCE)
    )]
    pub(crate) view_distance: f64,
    /// Worker threads generating patches, 0..=256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::THREADS))]
    pub(crate) threads: usize,
    /// A world recipe (default: the shipped templates/worlds/endless_street.ron).
    #[arg(long)]
    pub(crate) recipe: Option<PathBuf>,
    /// Run as fast as possible instead of pacing 60 steps to a real second (generation
    /// then falls behind by design: not-ready steps are expected).
    #[arg(long)]
    pub(crate) fast: bool,
    /// Keep the street's patches in this file between runs (the window's and the
    /// headless runs'): a warm start reads them instead of generating them. A file of
    /// another world, data set or build, or a damaged one, is rebuilt. Default: a file per
    /// world in the user's cache folder (`$XDG_CACHE_HOME/crowdpatch/`, else
    /// `~/.cache/crowdpatch/`).
    #[arg(long, conflicts_with = "no_library")]
    pub(crate) library: Option<PathBuf>,
    /// Keep the patches in memory only: generate every one, read and write no file.
    #[arg(long)]
    pub(crate) no_library: bool,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

// Options of `City`.
#[derive(clap::Args)]
pub(crate) struct CityArgs {
    /// The window's options (without `--headless` / `--out`).
    #[cfg(feature = "window")]
    #[command(flatten)]
    pub(crate) window: WindowArgs,
    /// Building footprints: RFC 7946 GeoJSON, Polygon and MultiPolygon, WGS84 lon/lat.
    #[arg(long)]
    pub(crate) map: PathBuf,
    /// The city file to write (replaced atomically). Without it the city opens in a window.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// The city's boundary polygon (GeoJSON); default: the buildings' bounding box plus
    /// `--margin`.
    #[arg(long)]
    pub(crate) boundary: Option<PathBuf>,
    /// Coordinates are already projected, in metres.
    #[arg(long)]
    pub(crate) metres: bool,
    /// Margin around the buildings when no boundary is given, metres, 0..=10000.
    #[arg(
        long,
        default_value_t = 20.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::MARGIN)
    )]
    pub(crate) margin: f64,
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// SVG drawing of the cells and trajectories (default: OUT with .svg).
    #[arg(long)]
    pub(crate) svg: Option<PathBuf>,
    #[arg(long)]
    pub(crate) json: bool,
    /// Replace `--out` or `--svg` even if it is a crowdpatch database of another kind (a
    /// patch library, an asset database).
    #[arg(long)]
    pub(crate) force: bool,
}

// Options of `ExportWorld`.
#[derive(clap::Args)]
pub(crate) struct ExportWorldArgs {
    #[command(flatten)]
    pub(crate) source: WorldSource,
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Sampling step of trajectories, seconds, 0.001..=60.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = f64_in(&flags::SAMPLE_DT))]
    pub(crate) sample_dt: f64,
    /// What to write: `json`, the export schema; or a trajectory file, frame by frame every
    /// `--sample-dt` seconds: `csv` (frame,id,x,y,vx,vy, the layout of the ETH/UCY
    /// pedestrian recordings) or `jsonl` (one JSON object per frame).
    #[arg(long, value_enum, default_value_t = ExportFormat::Json)]
    pub(crate) format: ExportFormat,
    /// Recorded time of a `csv` or `jsonl` file, seconds, 0..=3600 (default: one period).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::RECORDED))]
    pub(crate) seconds: Option<f64>,
}

// Options of `ImportHuman`.
#[derive(clap::Args)]
pub(crate) struct ImportHumanArgs {
    /// The character: a GLB with one skin (Blender: File → Export → glTF Binary).
    pub(crate) file: PathBuf,
    /// The template's name (default: the file's name).
    #[arg(long)]
    pub(crate) name: Option<String>,
    /// The built-in template whose rig places the joints the file lacks (fingers, jaw, eyes).
    #[arg(long, value_enum, default_value_t = KindArg::Man)]
    pub(crate) kind: KindArg,
    /// A RON file mapping the file's joint names onto the project's (`(joints: {"Hips":
    /// "pelvis", …})`); default: the project's own names and Mixamo's.
    #[arg(long)]
    pub(crate) rig: Option<PathBuf>,
    /// The asset database (built on first use; rebuilt with the character).
    #[arg(long, default_value = "out/assets.db")]
    pub(crate) db: PathBuf,
}

/// The built-in kinds, on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum KindArg {
    Man,
    Woman,
    Child,
}

// Options of `ExportGltf`.
#[derive(clap::Args)]
pub(crate) struct ExportGltfArgs {
    /// Export the patches of this library, side by side (see `--patch`).
    #[arg(long, conflicts_with_all = ["street", "city"])]
    pub(crate) library: Option<PathBuf>,
    /// With `--library`: only these patch ids (default: all).
    #[arg(long, requires = "library")]
    pub(crate) patch: Vec<u64>,
    #[command(flatten)]
    pub(crate) source: WorldSource,
    /// Walkers and endogenous people as animated markers (default: skinned humans of the asset
    /// database, as the renderer draws them).
    #[arg(long)]
    pub(crate) points: bool,
    /// Export this human template of the asset database (`man`, `woman`, `child`, …) as a
    /// rigged character: its skinned mesh, skeleton and every skeletal clip as an animation.
    #[arg(long, conflicts_with_all = ["library", "street", "city", "points", "sample_dt", "seconds"])]
    pub(crate) template: Option<String>,
    /// The skinned humans' level of detail, 0 (finest) to 3 (default: 0 for `--template`, 2
    /// for a crowd).
    #[arg(long, conflicts_with = "points")]
    pub(crate) lod: Option<usize>,
    /// With `--template`: the appearance set whose colours the vertices carry (0: the first).
    #[arg(long, default_value_t = 0, requires = "template")]
    pub(crate) appearance: usize,
    /// The asset database of the skinned humans (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub(crate) db: PathBuf,
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Time between animation keyframes, seconds, 0.001..=60.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true, value_parser = f64_in(&flags::SAMPLE_DT))]
    pub(crate) sample_dt: f64,
    /// Animated time, seconds, 0..=3600 (default: one period).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::RECORDED))]
    pub(crate) seconds: Option<f64>,
}

#[cfg(feature = "render")]
// Options of `Render`.
#[derive(clap::Args)]
pub(crate) struct RenderArgs {
    /// Scene file (RON), e.g. templates/scenes/three_lods.ron.
    #[arg(long)]
    pub(crate) scene: PathBuf,
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Image size in pixels, 16..=8192.
    #[arg(long, default_value_t = 1280, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub(crate) width: u32,
    #[arg(long, default_value_t = 720, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub(crate) height: u32,
    /// Animation clock, seconds, 0..=86400 (default: the scene's).
    #[arg(long, allow_negative_numbers = true, value_parser = f64_in(&flags::ANIMATION_CLOCK))]
    pub(crate) time: Option<f64>,
    /// Colour humans by LOD (book Fig. 7.5: deformable blue, rigid red, impostor green).
    #[arg(long)]
    pub(crate) lod_debug: bool,
    /// Skin deformable meshes in a compute pre-pass instead of the vertex shader.
    #[arg(long)]
    pub(crate) compute_skinning: bool,
    /// The asset database (built on first use).
    #[arg(long, default_value = "out/assets.db")]
    pub(crate) db: PathBuf,
}

// Options of `Report`.
#[derive(clap::Args)]
pub(crate) struct ReportArgs {
    #[command(subcommand)]
    pub(crate) what: Option<ReportKind>,
}

#[cfg(feature = "render")]
// Options of `report render`.
#[derive(clap::Args)]
pub(crate) struct ReportRenderArgs {
    /// Image size in pixels, 16..=8192.
    #[arg(long, default_value_t = 640, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub(crate) width: u32,
    #[arg(long, default_value_t = 360, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::PIXELS))]
    pub(crate) height: u32,
    /// Crowd sizes, comma-separated, 1 to 16 of them, each 1..=1000000.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "200,2000,20000",
        allow_negative_numbers = true,
        value_parser = whole::<u32>(&flags::CROWD_SIZE)
    )]
    pub(crate) counts: Vec<u32>,
    /// Timed frames per configuration, 1..=1000. Times are medians from 5 frames on; with
    /// fewer, the report gives (and says it gives) their mean.
    #[arg(long, default_value_t = 2, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::FRAMES))]
    pub(crate) frames: u32,
    /// Skin in a compute pre-pass instead of the vertex shader.
    #[arg(long)]
    pub(crate) compute_skinning: bool,
    #[arg(long, default_value = "out/assets.db")]
    pub(crate) db: PathBuf,
    /// Folder for render.md, render.json and render.png.
    #[arg(long, default_value = "report")]
    pub(crate) out: PathBuf,
    /// Also save every measured frame as a PNG in this folder.
    #[arg(long)]
    pub(crate) images: Option<PathBuf>,
}

// Options of `report realism`.
#[derive(clap::Args)]
pub(crate) struct ReportRealismArgs {
    /// Seconds each source is watched (after a 30 s warm-up), 10–3600.
    #[arg(long, default_value_t = 180.0, allow_negative_numbers = true, value_parser = f64_in(&flags::WATCH))]
    pub(crate) seconds: f64,
    /// Street library patches generated for the library source, 1–1000.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::REPORT_PATCHES))]
    pub(crate) patches: usize,
    /// The map the city source is built from (GeoJSON).
    #[arg(long, default_value = "maps/blocks.geojson")]
    pub(crate) map: PathBuf,
    /// Folder for realism.md, realism.json and realism.png.
    #[arg(long, default_value = "report")]
    pub(crate) out: PathBuf,
    /// Print the rows as one JSON object (`{"rows": [...]}`) instead of markdown.
    #[arg(long)]
    pub(crate) json: bool,
}

// Options of `report accuracy`.
#[derive(clap::Args)]
pub(crate) struct ReportAccuracyArgs {
    #[arg(long, default_value = "street")]
    pub(crate) template: String,
    /// Inputs drawn per row (and per template in the generation table), 1–1000.
    #[arg(long, default_value_t = 40, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::REPORT_PATCHES))]
    pub(crate) patches: usize,
    /// Folder for accuracy.md and accuracy.png.
    #[arg(long, default_value = "report")]
    pub(crate) out: PathBuf,
    /// Print the sweep's rows as one JSON object (`{"rows": [...]}`) instead of markdown.
    #[arg(long)]
    pub(crate) json: bool,
}

// Options of `report assets`.
#[derive(clap::Args)]
pub(crate) struct ReportAssetsArgs {
    /// The asset database (built here if missing, rebuilt if outdated or corrupt).
    #[arg(long, default_value = "out/assets.db")]
    pub(crate) db: PathBuf,
    /// Write assets.md here too.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    #[arg(long)]
    pub(crate) json: bool,
}

#[cfg(feature = "render")]
// Options of `report street`.
#[derive(clap::Args)]
pub(crate) struct ReportStreetArgs {
    #[arg(long, default_value = "out/assets.db")]
    pub(crate) db: PathBuf,
    /// Folder for street.md and street.json.
    #[arg(long, default_value = "report")]
    pub(crate) out: PathBuf,
    /// Seconds of the fly-through, 1..=3600.
    #[arg(
        long,
        default_value_t = 120.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::FLY_SECONDS)
    )]
    pub(crate) fly_seconds: f64,
    /// Measured headless frames per size, 1..=1000 (medians from 5 frames on; with fewer,
    /// their mean, and the report says so).
    #[arg(long, default_value_t = 20, allow_negative_numbers = true, value_parser = whole::<u32>(&flags::FRAMES))]
    pub(crate) frames: u32,
    /// Skip the runs of the real window under xvfb-run.
    #[arg(long)]
    pub(crate) no_window: bool,
    /// Measure nothing: write street.md again from the measurements in OUT/street.json.
    #[arg(long)]
    pub(crate) from_json: bool,
}

// Options of `report index`.
#[derive(clap::Args)]
pub(crate) struct ReportIndexArgs {
    #[arg(long, default_value = "report")]
    pub(crate) out: PathBuf,
}

// Options of `report world`.
#[derive(clap::Args)]
pub(crate) struct ReportWorldArgs {
    /// Metres flown per variant count, 100..=1000000.
    #[arg(
        long,
        default_value_t = 3000.0,
        allow_negative_numbers = true,
        value_parser = f64_in(&flags::WORLD_DISTANCE)
    )]
    pub(crate) distance: f64,
    /// Folder for world.md and world.png.
    #[arg(long, default_value = "report")]
    pub(crate) out: PathBuf,
}

/// The value parser of every `f64` flag: a finite number in its declared range (NaN and
/// ±∞ refused), with an error naming what the flag is, its range and its unit.
pub(crate) fn f64_in(
    range: &'static FlagRange,
) -> impl Fn(&str) -> std::result::Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let FlagRange { what, lo, hi, unit } = *range;
        let range_text = format!("{what} must be a number in [{lo}, {hi}] {unit}");
        match text.trim().parse::<f64>() {
            Ok(x) if range.contains(x) => Ok(x),
            Ok(_) => Err(format!("{text} is out of range: {range_text}")),
            Err(_) => Err(format!("`{text}` is not a number: {range_text}")),
        }
    }
}

/// The value parser of every whole-number flag: its declared range (a negative number gets
/// the range in its error too, not "invalid digit").
pub(crate) fn whole<T>(range: &FlagRange) -> clap::builder::RangedI64ValueParser<T>
where
    T: TryFrom<i64> + Clone + Send + Sync + 'static,
    <T as TryFrom<i64>>::Error: Send + Sync + 'static + std::error::Error + ToString,
{
    clap::builder::RangedI64ValueParser::<T>::new().range(range.lo as i64..=range.hi as i64)
}

/// Where `export-world` and `export-gltf` take their world from.
#[derive(clap::Args, Clone, Debug)]
pub(crate) struct WorldSource {
    /// Export a stretch of the endless street.
    #[arg(long, requires_all = ["from", "to"], conflicts_with = "city")]
    pub(crate) street: bool,
    /// West end of the stretch, metres, -1000000..=1000000.
    #[arg(long, allow_hyphen_values = true, value_parser = f64_in(&flags::STREET_X))]
    pub(crate) from: Option<f64>,
    /// East end of the stretch, metres, -1000000..=1000000, at most 20000 m east of `--from`.
    #[arg(long, allow_hyphen_values = true, value_parser = f64_in(&flags::STREET_X))]
    pub(crate) to: Option<f64>,
    /// Export a city built by `crowdpatch city`.
    #[arg(long)]
    pub(crate) city: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Worker threads, 0..=256 (0: one per core).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = whole::<usize>(&flags::THREADS))]
    pub(crate) threads: usize,
    #[arg(long)]
    pub(crate) recipe: Option<PathBuf>,
}

/// What `export` and `export-world` write.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ExportFormat {
    Json,
    Csv,
    Jsonl,
}

impl ExportFormat {
    /// The trajectory-file format, `None` for the export schema.
    pub(crate) fn recording(self) -> Option<RecordingFormat> {
        match self {
            Self::Json => None,
            Self::Csv => Some(RecordingFormat::Csv),
            Self::Jsonl => Some(RecordingFormat::Jsonl),
        }
    }
}
