//! The window (the endless street, or a city seen from above) and the headless render: the
//! asset database opened, the scene built by the library, the viewer run, what it measured
//! printed.

use std::path::Path;
#[cfg(feature = "window")]
use std::process::ExitCode;

use super::error::Result;

use crate::crowd::assets::{AssetDb, Assets};
#[cfg(feature = "window")]
use crate::output::{FileKind, check_output, write_atomic};
#[cfg(feature = "window")]
use crate::template::DataSet;

#[cfg(feature = "window")]
use super::args::WindowArgs;

/// Opens (or builds, with a note) the asset database.
pub(crate) fn open_assets(db: &std::path::Path) -> Result<Assets> {
    if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
        crate::report::ensure_dir(dir)?;
    }
    if !db.exists() {
        eprintln!("building the asset database {} (first use, about a minute)…", db.display());
    }
    Ok(AssetDb::open_or_build(db)?.assets)
}

/// The impostor atlas cache beside the asset database `db` (`out/assets.db` →
/// `out/assets.impostors/`).
pub(crate) fn atlas_cache(db: &Path) -> Result<crate::render::AtlasCache> {
    Ok(crate::render::AtlasCache {
        folder: db.with_extension("impostors"),
        build: super::world_commands::build_identity()?,
    })
}

/// Where deformable meshes are skinned.
pub(crate) fn skinning(compute: bool) -> crate::render::Skinning {
    if compute { crate::render::Skinning::ComputePrepass } else { crate::render::Skinning::VertexShader }
}

/// `crowdpatch render`: one frame of a scene file, headless, into a PNG.
pub fn render_scene(args: super::args::RenderArgs) -> Result<std::process::ExitCode> {
    use super::error::Context;
    use crate::render::{Headless, PreparedScene};
    let super::args::RenderArgs { scene, out, width, height, time, lod_debug, compute_skinning, db } = args;
    crate::output::check_output(&out, crate::output::FileKind::Other, &[scene.as_path(), db.as_path()], false)?;
    let desc = crate::render::SceneDesc::load(&scene)?;
    let assets = open_assets(&db)?;
    let prepared = PreparedScene::new(&desc, &assets, time)?;
    let mut settings = prepared.settings.clone();
    settings.lod_debug |= lod_debug;
    let cache = atlas_cache(&db)?;
    let bake = crate::render::BakeOptions { cache: Some(&cache), ..Default::default() };
    let mut h = Headless::new(&assets, &prepared.kits_in_use(), &bake, skinning(compute_skinning), (width, height))?;
    let (img, stats) = h.shot(&assets, &prepared, &settings)?;
    if stats.compute_fallback {
        eprintln!(
            "note: the skinned vertices of this frame exceed the GPU's buffer limit; the vertex shader skinned them"
        );
    }
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).context("encoding the PNG")?;
    crate::output::write_atomic(&out, &png)?;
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
    Ok(std::process::ExitCode::SUCCESS)
}

/// Says so when there is no display, or when an output path of the window (screenshot,
/// frame times) would lose data, before a minute goes on the assets.
/// (--width and --height are in range: clap checked them.)
#[cfg(feature = "window")]
fn check_window(args: &WindowArgs) -> Result<()> {
    use crate::app::ViewerError;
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
pub fn street_window(
    args: &WindowArgs,
    data: DataSet,
    recipe: Option<&Path>,
    seed: u64,
    threads: usize,
    library: super::world_commands::PatchStore<'_>,
) -> Result<ExitCode> {
    use crate::app::WorldScene;
    use crate::world::StreetConfig;

    check_window(args)?;
    let assets = open_assets(&args.assets)?;
    let layout = super::world_commands::street_layout(data, recipe, seed)?;
    let config = StreetConfig { view_ahead: 160.0, threads, wait_for_view: false, ..StreetConfig::default() };
    let library = super::world_commands::patch_library(&layout, library, false)?;
    let mut scene = WorldScene::street(layout, library, config, 0.0, &assets)?;
    apply_mix(args, &assets, &mut scene)?;
    run(args, &assets, scene, "crowdpatch — the endless street", None)
}

/// Opens a city from a map in a window, streamed: the map read and cut into cells, the cells
/// around the first view generated before the window opens, the rest generated around the
/// camera on the worker as it moves (`world::CityStream`); cells nobody comes near are never
/// generated, so any map the partition takes opens in seconds.
#[cfg(feature = "window")]
pub fn city_window(data: DataSet, args: super::args::CityArgs) -> Result<ExitCode> {
    use std::sync::Arc;

    use super::error::Context as _;
    use crate::app::{CameraMode, CameraRig, WorldScene};
    use crate::world::city::{CityDrawing, MapOptions};
    use crate::world::{CityOptions, CityStream, STREAM_RADIUS, StreamedCity, StreetRecipe};

    let super::args::CityArgs { map, boundary, metres, margin, seed, window, .. } = args;
    check_window(&window)?;
    let assets = open_assets(&window.assets)?;
    let map_opts = MapOptions { metres, margin, ..MapOptions::default() };
    let spinner = super::console::spinner("reading the map and generating the first view…");
    let behaviour = StreetRecipe::endless_street(&data)?.behaviour;
    let opts = CityOptions { seed, ..CityOptions::default() };
    let period = opts.period;
    let mut city = StreamedCity::open(&map, boundary.as_deref(), &map_opts, Arc::new(data), opts)
        .with_context(|| format!("opening the city of {}", map.display()))?;
    let drawing = CityDrawing::new(&city.map, city.generator.partition());
    let start = CameraRig {
        mode: CameraMode::Fly,
        position: city.eye,
        yaw: city.yaw,
        pitch: city.pitch,
        ..CameraRig::default()
    };
    let placed = city.generate_first_view()?;
    spinner.finish_and_clear();
    println!(
        "{}: {} cells, {} buildings; {} cells generated for the first view, the rest streamed around the camera",
        map.display(),
        city.centres.len(),
        city.map.buildings.len(),
        placed.len()
    );
    let ids: Vec<usize> = placed.iter().map(|p| p.id as usize).collect();
    let stream = CityStream::spawn(city.generator, STREAM_RADIUS, ids);
    let mut scene = WorldScene::streamed_city(placed, Some(stream), drawing, period, 0.0, &behaviour, &assets)?;
    apply_mix(&window, &assets, &mut scene)?;
    run(&window, &assets, scene, &format!("crowdpatch — {}", map.display()), Some(start))
}

/// `--mix`: each template's share of the people, by the asset database's template names.
#[cfg(feature = "window")]
fn apply_mix(
    args: &WindowArgs,
    assets: &crate::crowd::assets::Assets,
    scene: &mut crate::app::WorldScene,
) -> Result<()> {
    if let Some(spec) = &args.mix {
        let names: Vec<&str> = assets.templates.iter().map(|t| t.template.name.as_str()).collect();
        let mix = crate::crowd::frame::TemplateMix::parse(spec, &names)
            .map_err(|e| super::error::CommandError::Message(format!("--mix: {e}")))?;
        scene.set_template_mix(mix);
    }
    Ok(())
}

/// Runs the window on `scene` and prints what it measured.
#[cfg(feature = "window")]
fn run(
    args: &WindowArgs,
    assets: &Assets,
    mut scene: crate::app::WorldScene,
    title: &str,
    start: Option<crate::app::CameraRig>,
) -> Result<ExitCode> {
    use crate::app::CameraRig;
    use crate::app::FlyScript;
    use crate::app::StepOptions;
    use crate::app::ViewerSettings;
    use crate::app::{ViewerOptions, run_viewer};

    let script = args.script.as_deref().map(FlyScript::load).transpose()?;
    // Only a street counts late steps; a city's window has none to report.
    let is_street = scene.street_world().is_some();
    // The first view (patches generated on the workers) behind a progress line.
    let spinner = super::console::spinner("generating the first view…");
    let eye = start.as_ref().map_or(CameraRig::default().position, |r| r.position);
    let first = ViewerSettings::default();
    scene.step(eye, 0.0, 0.0, &first.effects, StepOptions { density: 1.0, view: None }, assets)?;
    spinner.finish_and_clear();
    let started = *super::console::STARTED.get_or_init(std::time::Instant::now);
    let first_view_s = started.elapsed().as_secs_f64();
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
        effects: args.effects.as_deref().map(crate::render::Effects::load).transpose()?,
        started,
        atlas_cache: Some(atlas_cache(&args.assets)?),
    };
    let report = run_viewer(options, assets, scene)?;
    println!("{}", report.summary(is_street, first_view_s));
    if let Some(path) = &args.frames_json {
        write_atomic(path, serde_json::to_string(&report.frame_ms)?.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}
