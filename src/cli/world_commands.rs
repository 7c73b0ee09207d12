//! The commands on worlds: `street --headless`, `city --out`, `export-world`, `export-gltf`
//! and `import-human`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use super::console::{progress, spinner};
use super::error::{Context, Result, bail};
use crate::library::LibraryStore;
use crate::output::{FileKind, OutputFile, check_output};
use crate::patch::GenerationConfig;
use crate::report::city_description;
use crate::template::DataSet;
use crate::world::city::MapOptions;
use crate::world::{
    CameraPath, CityBuild, CityOptions, HeadlessOptions, PatchLibrary, Placed, RecordingOptions, StreetConfig,
    StreetLayout, StreetRecipe, build_city_from_map, check_stretch, open_city, run_headless_with_progress,
    street_stretch, write_glb_points, write_placed,
};

use super::args::{CityArgs, ExportGltfArgs, ExportWorldArgs, StreetArgs, WorldSource};
use super::library_commands::{check_seconds, chosen_ids, library_gallery, record};

/// This build's identity for the patch and impostor caches: a hash of the running executable (any rebuild
/// gets a new one, so a cache never outlives the code that generated it).
pub(crate) fn build_identity() -> Result<String> {
    let exe = std::env::current_exe().context("finding the running executable")?;
    let bytes = std::fs::read(&exe).with_context(|| format!("reading {}", exe.display()))?;
    Ok(format!("{:08x}-{}", crc32fast::hash(&bytes), bytes.len()))
}

/// Where the street's patches persist between runs.
#[derive(Clone, Copy)]
pub enum PatchStore<'a> {
    /// Nowhere (`--no-library`).
    Memory,
    /// In this file (`--library FILE`).
    File(&'a Path),
    /// In the user's cache folder, one file per world (the default).
    UserCache,
}

impl StreetArgs {
    /// Where `--library` / `--no-library` say the patches persist.
    pub fn store(&self) -> PatchStore<'_> {
        match (&self.library, self.no_library) {
            (Some(path), _) => PatchStore::File(path),
            (None, true) => PatchStore::Memory,
            (None, false) => PatchStore::UserCache,
        }
    }
}

/// The street's patch library: in memory, or backed by a cache file (see [`PatchStore`]).
pub(crate) fn patch_library(layout: &StreetLayout, store: PatchStore<'_>, quiet: bool) -> Result<Arc<PatchLibrary>> {
    use crate::world::{CacheOpen, PatchCache, cache_identity, default_cache_path};
    let path = match store {
        PatchStore::Memory => None,
        PatchStore::File(path) => Some(path.to_owned()),
        PatchStore::UserCache => default_cache_path(layout),
    };
    let Some(path) = path else { return Ok(Arc::new(PatchLibrary::new())) };
    let path = path.as_path();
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

/// The endless street's layout: from `recipe`, or the shipped one.
pub(crate) fn street_layout(data: DataSet, recipe: Option<&Path>, seed: u64) -> Result<Arc<StreetLayout>> {
    let recipe = match recipe {
        Some(p) => StreetRecipe::load(p, &data)?,
        None => StreetRecipe::endless_street(&data)?,
    };
    Ok(Arc::new(StreetLayout::new(recipe, Arc::new(data), seed, GenerationConfig::default())?))
}

/// `crowdpatch street --headless`: the headless run and its verdict (the window is
/// `window::street_window`).
pub fn street_headless(data: DataSet, args: StreetArgs) -> Result<ExitCode> {
    let library_store = args.store();
    let StreetArgs { duration, camera_speed, seed, view_distance, threads, ref recipe, fast, json, .. } = args;
    let layout = street_layout(data, recipe.as_deref(), seed)?;
    let street = StreetConfig { view_ahead: view_distance, threads, ..StreetConfig::default() };
    let library = patch_library(&layout, library_store, json)?;
    let opts =
        HeadlessOptions { duration, camera_speed, street, real_time: !fast, library, ..HeadlessOptions::default() };
    let bar = progress(0, "walking the street", "steps", json);
    let r = run_headless_with_progress(layout, &opts, &|step, steps| {
        bar.set_length(steps);
        bar.set_position(step);
    })?;
    bar.finish_and_clear();
    if json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!("{r}");
    }
    let problems = r.problems();
    for p in &problems {
        eprintln!("error: {p}");
    }
    Ok(if problems.is_empty() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// Builds the whole city of `map` behind a progress bar of its cells (`city --out`; the
/// window streams it instead, through `world::StreamedCity`).
pub(crate) fn build_city(
    data: &DataSet,
    map: &Path,
    boundary: Option<&Path>,
    map_opts: &MapOptions,
    seed: u64,
    quiet: bool,
    journal: Option<(&Path, &str)>,
) -> Result<CityBuild> {
    let bar = progress(0, "generating the city's patches", "cells", quiet);
    let report = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let opts = CityOptions { seed, ..CityOptions::default() };
    let build = build_city_from_map(map, boundary, map_opts, data, &opts, &report, journal)?;
    bar.finish_and_clear();
    if let Some((path, resumed)) = &build.journal
        && *resumed > 0
    {
        eprintln!("resumed an interrupted build: {resumed} cells taken from {}", path.display());
    }
    Ok(build)
}

/// `crowdpatch city --out`: the city file and its drawing (without `--out`, the window:
/// `window::city_window`).
pub fn city_file(data: &DataSet, args: CityArgs, out: &Path) -> Result<ExitCode> {
    let CityArgs { map, boundary, metres, margin, seed, svg, json, force, .. } = args;
    let svg = svg.unwrap_or_else(|| out.with_extension("svg"));
    // Before any work: neither output may replace an input, each other, or a database of
    // another kind.
    let inputs: Vec<&Path> = std::iter::once(map.as_path()).chain(boundary.as_deref()).collect();
    check_output(out, FileKind::City, &inputs, force)?;
    if svg == out {
        bail!("--svg and --out are the same file ({}); give two different paths", out.display());
    }
    check_output(&svg, FileKind::Other, &[inputs.as_slice(), &[out]].concat(), force)?;
    let map_opts = MapOptions { metres, margin, ..MapOptions::default() };
    // What the build does is kept beside the output as it goes: a killed build resumes.
    let journal = crate::world::CityJournal::path_for(out);
    let build_name = build_identity()?;
    let mut build = build_city(data, &map, boundary.as_deref(), &map_opts, seed, json, Some((&journal, &build_name)))?;
    build.write(out, &svg, &map.display().to_string(), seed)?;
    let links = build.links();
    if json {
        println!("{}", build.to_json(&links));
    } else {
        println!("{}", city_description(&build, &links));
        println!("wrote {} and {}", out.display(), svg.display());
    }
    Ok(ExitCode::SUCCESS)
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
                // The stretch's bounds are world's rule; here, which flags gave them, checked
                // before any work.
                let (from, to) = (self.from.unwrap_or(0.0), self.to.unwrap_or(0.0));
                check_stretch(from, to).with_context(|| format!("--from {from} --to {to}"))?;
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

/// `crowdpatch export-gltf`.
pub fn export_gltf(data: DataSet, args: ExportGltfArgs) -> Result<ExitCode> {
    let ExportGltfArgs { library, patch, source, points, out, sample_dt, seconds, template, lod, appearance, db } =
        args;
    if let Some(name) = template {
        return export_template_gltf(&name, lod.unwrap_or(0), appearance, &db, &out);
    }
    let opts = RecordingOptions { frame_dt: sample_dt, duration: seconds.unwrap_or(0.0), start: 0.0 };
    opts.frames()?;
    let mut inputs = source.inputs();
    inputs.extend(library.as_deref());
    check_output(&out, FileKind::Other, &inputs, false)?;
    // Skinned humans behave as the street's recipe says (or the one given).
    let behaviour = match (&source.recipe, points) {
        (_, true) => None,
        (Some(p), false) => Some(StreetRecipe::load(p, &data)?.behaviour),
        (None, false) => Some(StreetRecipe::endless_street(&data)?.behaviour),
    };
    let placed = match &library {
        Some(lib) => {
            let store = LibraryStore::open_read_only(lib)?;
            library_gallery(&store, &chosen_ids(&store, patch)?)?
        }
        None => source.placed(data)?,
    };
    let period = placed[0].patch.period();
    let opts = RecordingOptions { duration: seconds.unwrap_or(period), ..opts };
    let mut file = OutputFile::create(&out)?;
    let (_, summary) = match &behaviour {
        None => write_glb_points(&placed, &opts, &mut file).with_context(|| format!("writing {}", out.display()))?,
        Some(behaviour) => {
            let assets = crate::crowd::assets::AssetDb::open_or_build(&db)?.assets;
            crate::crowd::write_glb_skinned(&placed, &opts, &assets, behaviour, lod.unwrap_or(2), &mut file)
                .with_context(|| format!("writing {}", out.display()))?
        }
    };
    file.commit()?;
    println!(
        "exported {} patches to {}: {} walkers and {} endogenous people ({}) over {} frames, {} static objects, {} bytes",
        placed.len(),
        out.display(),
        summary.walkers,
        summary.endogenous,
        if points { "markers" } else { "skinned humans" },
        summary.frames,
        summary.statics,
        summary.bytes
    );
    Ok(ExitCode::SUCCESS)
}

/// `crowdpatch export-gltf --template NAME`: one human template as a rigged, animated GLB.
fn export_template_gltf(name: &str, lod: usize, appearance: usize, db: &Path, out: &Path) -> Result<ExitCode> {
    use crate::crowd::assets::{AssetDb, write_template_glb};
    check_output(out, FileKind::Other, &[db], false)?;
    if !db.exists() {
        eprintln!("building the asset database {} (first use)…", db.display());
    }
    let assets = AssetDb::open_or_build(db)?.assets;
    let Some(t) = assets.templates.iter().find(|t| t.template.name == name) else {
        let names: Vec<&str> = assets.templates.iter().map(|t| t.template.name.as_str()).collect();
        bail!("{} has no template {name:?}; it has {}", db.display(), names.join(", "));
    };
    let mut file = OutputFile::create(out)?;
    let s = write_template_glb(t, lod, appearance, &mut file)?;
    file.commit()?;
    println!(
        "exported template {name} (LOD {lod}, appearance {appearance}) to {}: {} joints, {} vertices, {} triangles, {} animations{}, {} bytes",
        out.display(),
        s.joints,
        s.vertices,
        s.triangles,
        s.animations,
        if s.skipped_clips > 0 { format!(" ({} empty clips left out)", s.skipped_clips) } else { String::new() },
        s.bytes
    );
    Ok(ExitCode::SUCCESS)
}

/// `crowdpatch import-human`: checks the character imports, keeps it beside the asset
/// database and rebuilds the database with it.
pub fn import_human(args: super::args::ImportHumanArgs) -> Result<ExitCode> {
    use super::args::KindArg;
    use crate::crowd::assets::{AssetDb, HumanKind, ImportRecord, RigMapping, import_human, keep_import};
    let super::args::ImportHumanArgs { file, name, kind, rig, db } = args;
    let name = match name {
        Some(n) => n,
        None => file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
    };
    ImportRecord::check_name(&name)?;
    let kind = match kind {
        KindArg::Man => HumanKind::Man,
        KindArg::Woman => HumanKind::Woman,
        KindArg::Child => HumanKind::Child,
    };
    let rig = rig.as_deref().map(RigMapping::load).transpose()?.unwrap_or_else(RigMapping::shipped);
    let bytes = std::fs::read(&file).with_context(|| format!("reading {}", file.display()))?;
    let imported = import_human(&bytes, &name, kind, &rig).with_context(|| format!("importing {}", file.display()))?;
    let template = &imported.template;
    let record = ImportRecord { name: name.clone(), kind, rig };
    keep_import(&db, &bytes, &record)?;
    let built = AssetDb::rebuild(&db)?;
    let count = built.assets.templates.len();
    println!(
        "imported {} as template {name}: {} joints, LODs of {} triangles, {} appearance sets; {} now holds {count} templates ({:.1} s)",
        file.display(),
        template.skeleton.len(),
        template.lods.iter().map(|m| m.triangle_count().to_string()).collect::<Vec<_>>().join("/"),
        template.appearances.len(),
        db.display(),
        built.build_seconds
    );
    if !imported.reposed.is_empty() {
        let bones: Vec<String> = imported.reposed.iter().map(|r| format!("{} {:.0}°", r.joint, r.degrees)).collect();
        println!("bound in another posture: turned onto the rig's {}", bones.join(", "));
    }
    Ok(ExitCode::SUCCESS)
}

/// `crowdpatch export-world`.
pub fn export_world(data: DataSet, args: ExportWorldArgs) -> Result<ExitCode> {
    let ExportWorldArgs { source, out, sample_dt, format, seconds } = args;
    check_seconds(format, seconds, sample_dt)?;
    check_output(&out, FileKind::Other, &source.inputs(), false)?;
    // A 20 km stretch takes seconds: say what is going on.
    let spinner = spinner("generating the stretch and writing the export…");
    let placed = source.placed(data)?;
    if let Some(format) = format.recording() {
        spinner.set_message("recording the walkers…");
        record(&placed, sample_dt, seconds, format, &out, || spinner.finish_and_clear())?;
        return Ok(ExitCode::SUCCESS);
    }
    // Streamed: one patch's samples in memory at a time, the file moved into place only
    // when whole.
    let mut file = OutputFile::create(&out)?;
    write_placed(&placed, sample_dt, &mut file).with_context(|| format!("writing {}", out.display()))?;
    file.commit()?;
    spinner.finish_and_clear();
    println!("exported {} patches to {}", placed.len(), out.display());
    Ok(ExitCode::SUCCESS)
}
