//! The window (the endless street, or a city seen from above) and the headless render: the
//! asset database opened, the scene built by the library, the viewer run, what it measured
//! printed.

#[cfg(feature = "window")]
use std::path::Path;
#[cfg(feature = "window")]
use std::process::ExitCode;

use anyhow::Result;

use crowdpatch::crowd::assets::{AssetDb, Assets};
#[cfg(feature = "window")]
use crowdpatch::output::{FileKind, check_output, write_atomic};
#[cfg(feature = "window")]
use crowdpatch::template::DataSet;

#[cfg(feature = "window")]
use crate::args::WindowArgs;

/// Opens (or builds, with a note) the asset database.
pub(crate) fn open_assets(db: &std::path::Path) -> Result<Assets> {
    if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
        crowdpatch::report::ensure_dir(dir)?;
    }
    if !db.exists() {
        eprintln!("building the asset database {} (first use, about a minute)…", db.display());
    }
    Ok(AssetDb::open_or_build(db)?.assets)
}

/// The impostor atlas cache beside the asset database `db` (`out/assets.db` →
/// `out/assets.impostors/`).
pub(crate) fn atlas_cache(db: &Path) -> Result<crowdpatch::render::AtlasCache> {
    Ok(crowdpatch::render::AtlasCache {
        folder: db.with_extension("impostors"),
        build: crate::commands::build_identity()?,
    })
}

/// Where deformable meshes are skinned.
pub(crate) fn skinning(compute: bool) -> crowdpatch::render::Skinning {
    if compute { crowdpatch::render::Skinning::ComputePrepass } else { crowdpatch::render::Skinning::VertexShader }
}

/// `crowdpatch render`: one frame of a scene file, headless, into a PNG.
pub(crate) fn render(args: crate::args::RenderArgs) -> Result<std::process::ExitCode> {
    use anyhow::Context;
    use crowdpatch::render::{Headless, PreparedScene};
    let crate::args::RenderArgs { scene, out, width, height, time, lod_debug, compute_skinning, db } = args;
    crowdpatch::output::check_output(
        &out,
        crowdpatch::output::FileKind::Other,
        &[scene.as_path(), db.as_path()],
        false,
    )?;
    let desc = crowdpatch::render::SceneDesc::load(&scene)?;
    let assets = open_assets(&db)?;
    let prepared = PreparedScene::new(&desc, &assets, time)?;
    let mut settings = prepared.settings.clone();
    settings.lod_debug |= lod_debug;
    let cache = atlas_cache(&db)?;
    let bake = crowdpatch::render::BakeOptions { cache: Some(&cache), ..Default::default() };
    let mut h = Headless::new(&assets, &prepared.kits_in_use(), &bake, skinning(compute_skinning), (width, height))?;
    let (img, stats) = h.shot(&assets, &prepared, &settings)?;
    if stats.compute_fallback {
        eprintln!(
            "note: the skinned vertices of this frame exceed the GPU's buffer limit; the vertex shader skinned them"
        );
    }
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).context("encoding the PNG")?;
    crowdpatch::output::write_atomic(&out, &png)?;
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
    use crowdpatch::app::ViewerError;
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
pub(crate) fn open_street(
    args: &WindowArgs,
    data: DataSet,
    recipe: Option<&Path>,
    seed: u64,
    threads: usize,
    library: crate::commands::PatchStore<'_>,
) -> Result<ExitCode> {
    use crowdpatch::app::WorldScene;
    use crowdpatch::world::StreetConfig;

    check_window(args)?;
    let assets = open_assets(&args.assets)?;
    let layout = crate::commands::street_layout(data, recipe, seed)?;
    let config = StreetConfig { view_ahead: 160.0, threads, wait_for_view: false, ..StreetConfig::default() };
    let library = crate::commands::patch_library(&layout, library, false)?;
    let mut scene = WorldScene::street(layout, library, config, 0.0, &assets)?;
    apply_mix(args, &assets, &mut scene)?;
    run(args, &assets, scene, "crowdpatch — the endless street", None)
}

/// Opens a city from a map in a window, streamed: the map read and cut into cells, the cells
/// around the first view generated before the window opens, the rest generated around the
/// camera on the worker as it moves (`world::CityStream`); cells nobody comes near are never
/// generated, so any map the partition takes opens in seconds.
#[cfg(feature = "window")]
pub(crate) fn open_city(data: DataSet, args: crate::args::CityArgs) -> Result<ExitCode> {
    use std::sync::Arc;

    use anyhow::Context as _;
    use crowdpatch::app::WorldScene;
    use crowdpatch::app::{CameraMode, CameraRig};
    use crowdpatch::world::city::{CityDrawing, MapOptions, RegionLimits, partition_within, read_map};
    use crowdpatch::world::{
        CityGenerator, CityOptions, CityStream, FIRST_VIEW_RADIUS, STREAM_RADIUS, StreetRecipe, cell_centres,
        cells_near, first_view, generate_around,
    };

    let crate::args::CityArgs { map, boundary, metres, margin, seed, window, .. } = args;
    check_window(&window)?;
    let assets = open_assets(&window.assets)?;
    let map_opts = MapOptions { metres, margin, limits: RegionLimits::STREAMED, ..MapOptions::default() };
    let spinner = crate::commands::spinner("reading the map and generating the first view…");
    let city_map =
        read_map(&map, boundary.as_deref(), &map_opts).with_context(|| format!("reading {}", map.display()))?;
    let cells = partition_within(&city_map, &RegionLimits::STREAMED)
        .with_context(|| format!("cutting the free space of {} into cells", map.display()))?;
    let drawing = CityDrawing::new(&city_map, &cells);
    let behaviour = StreetRecipe::endless_street(&data)?.behaviour;
    let opts = CityOptions { seed, ..CityOptions::default() };
    let period = opts.period;
    let total = cells.cells.len();
    let mut generator = CityGenerator::new(Arc::new(cells), Arc::new(data), opts)?;
    let centres = cell_centres(&generator);
    let spots: Vec<(glam::DVec2, usize)> = centres.iter().map(|c| (*c, 1)).collect();
    let (position, yaw, pitch) = first_view(&city_map, &spots);
    let start = CameraRig { mode: CameraMode::Fly, position, yaw, pitch, ..CameraRig::default() };
    // The spot the first view looks at, on the ground.
    let look = glam::DVec2::new(position.x, -position.z)
        + glam::DVec2::from_angle(yaw) * (position.y / (-pitch).tan().max(1e-3));
    let first = cells_near(&centres, look, FIRST_VIEW_RADIUS);
    generate_around(&mut generator, &centres, look, FIRST_VIEW_RADIUS, |_, _, _| true)?;
    let placed: Vec<crowdpatch::world::Placed> = first.iter().filter_map(|&i| generator.placed(i)).collect();
    spinner.finish_and_clear();
    println!(
        "{}: {total} cells, {} buildings; {} cells generated for the first view, the rest streamed around the camera",
        map.display(),
        city_map.buildings.len(),
        placed.len()
    );
    let ids: Vec<usize> = placed.iter().map(|p| p.id as usize).collect();
    let stream = CityStream::spawn(generator, STREAM_RADIUS, ids);
    let mut scene = WorldScene::streamed_city(placed, Some(stream), drawing, period, 0.0, &behaviour, &assets)?;
    apply_mix(&window, &assets, &mut scene)?;
    run(&window, &assets, scene, &format!("crowdpatch — {}", map.display()), Some(start))
}

/// `--mix`: each template's share of the people, by the asset database's template names.
#[cfg(feature = "window")]
fn apply_mix(
    args: &WindowArgs,
    assets: &crowdpatch::crowd::assets::Assets,
    scene: &mut crowdpatch::app::WorldScene,
) -> Result<()> {
    if let Some(spec) = &args.mix {
        let names: Vec<&str> = assets.templates.iter().map(|t| t.template.name.as_str()).collect();
        let mix =
            crowdpatch::crowd::frame::TemplateMix::parse(spec, &names).map_err(|e| anyhow::anyhow!("--mix: {e}"))?;
        scene.set_template_mix(mix);
    }
    Ok(())
}

/// Runs the window on `scene` and prints what it measured.
#[cfg(feature = "window")]
fn run(
    args: &WindowArgs,
    assets: &Assets,
    mut scene: crowdpatch::app::WorldScene,
    title: &str,
    start: Option<crowdpatch::app::CameraRig>,
) -> Result<ExitCode> {
    use crowdpatch::app::CameraRig;
    use crowdpatch::app::FlyScript;
    use crowdpatch::app::StepOptions;
    use crowdpatch::app::ViewerSettings;
    use crowdpatch::app::{ViewerOptions, run_viewer};
    use crowdpatch::report::FrameTimes;

    let script = args.script.as_deref().map(FlyScript::load).transpose()?;
    // Only a street counts late steps; a city's window has none to report.
    let is_street = scene.street_world().is_some();
    // The first view (patches generated on the workers) behind a progress line.
    let spinner = crate::commands::spinner("generating the first view…");
    let eye = start.as_ref().map_or(CameraRig::default().position, |r| r.position);
    let first = ViewerSettings::default();
    scene.step(eye, 0.0, 0.0, &first.effects, StepOptions { density: 1.0, view: None }, assets)?;
    spinner.finish_and_clear();
    let started = *crate::STARTED.get_or_init(std::time::Instant::now);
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
        effects: args.effects.as_deref().map(crowdpatch::render::Effects::load).transpose()?,
        started,
        atlas_cache: Some(atlas_cache(&args.assets)?),
    };
    let report = run_viewer(options, assets, scene)?;
    // What was not measured (no frame interval, no street) prints "—", never 0. The line is
    // for people; `report street` reads the window's JSON statistics instead.
    let late = if is_street { report.late_steps.to_string() } else { "—".to_string() };
    let l = &report.last.per_level;
    println!(
        "{} frames at {}×{} on {}: {}; {late} late street steps",
        report.frames,
        report.size.0,
        report.size.1,
        report.adapter,
        FrameTimes::describe(FrameTimes::of(&report.frame_ms)),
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
    if let Some(first) = report.first_frame_s {
        use crowdpatch::render::AtlasCacheUse;
        let u = &report.upload;
        let atlases = format!("{} keyframes, {:.0} MB", u.impostor_keyframes, u.atlas_bytes as f64 / 1e6);
        let how = match &u.atlas_cache {
            AtlasCacheUse::Off => format!("baked ({atlases}), not cached"),
            AtlasCacheUse::Read(path) => format!("read from {} ({atlases})", path.display()),
            AtlasCacheUse::Written { path, why } => {
                format!("baked ({atlases}) and cached in {} ({why})", path.display())
            }
            AtlasCacheUse::NotWritten { why, .. } => format!("baked ({atlases}), not cached: {why}"),
        };
        println!(
            "first frame {first:.2} s after start: the first view ready at {first_view_s:.2} s, then the GPU set-up {:.2} s, of which the impostor atlases {:.2} s ({how})",
            report.gpu_setup_s, u.bake_seconds
        );
    }
    if let Some(path) = &args.frames_json {
        write_atomic(path, serde_json::to_string(&report.frame_ms)?.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}
