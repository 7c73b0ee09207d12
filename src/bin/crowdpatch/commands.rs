//! What each command does: one library call per command, its result printed. The rules
//! (what a library accepts, how a city is built, what counts as a failed run) live in the
//! library; here are the flags' meaning, progress bars and exit codes.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};

use crowdpatch::export::{ExportStream, patch_svg};
use crowdpatch::library::{BakeOptions, BakeSummary, LibraryStore, audit_library, bake, merge};
use crowdpatch::output::{FileKind, OutputFile, check_output, write_atomic};
use crowdpatch::patch::GenerationConfig;
use crowdpatch::report::{city_description, patch_description};
use crowdpatch::template::DataSet;
use crowdpatch::world::city::MapOptions;
use crowdpatch::world::{
    CameraPath, CityBuild, CityOptions, HeadlessOptions, PatchLibrary, Placed, RecordingFormat, RecordingOptions,
    StreetConfig, StreetLayout, StreetRecipe, build_city_from_map, gallery, open_city, run_headless_with_progress,
    street_stretch, write_glb_points, write_placed, write_recording,
};

use crate::args::{
    BakeArgs, CityArgs, DemoArgs, ExportArgs, ExportFormat, ExportGltfArgs, ExportWorldArgs, InspectArgs, MergeArgs,
    StreetArgs, VerifyArgs, WorldSource,
};

/// The one progress bar of every long command: on stderr (indicatif draws nothing when stderr
/// is not a terminal), counting `unit`s.
pub(crate) fn progress(len: u64, message: &str, unit: &str, hidden: bool) -> ProgressBar {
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

/// A spinner with `message` (for steps whose length is not known).
pub(crate) fn spinner(message: &str) -> ProgressBar {
    let spinner = ProgressBar::new_spinner().with_message(message.to_owned());
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner
}

/// `crowdpatch demo`: bake, verify and draw a small library of each of four templates.
pub(crate) fn demo(data: &DataSet, args: DemoArgs) -> Result<ExitCode> {
    let DemoArgs { out, count } = args;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut failed = 0;
    for template in ["street", "crossing", "building", "plaza"] {
        let db = out.join(format!("{template}.db"));
        let summary = run_bake(data, &BakeOptions::new(template, count, 1, 10.0), &db, false)?;
        println!("{summary}");
        if !verify_library(&db, false)? {
            failed += 1;
        }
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

fn run_bake(data: &DataSet, opts: &BakeOptions, out: &Path, quiet: bool) -> Result<BakeSummary> {
    let ids = opts.ids();
    let bar = progress(ids.end - ids.start, &format!("baking {}", opts.template), "patches", quiet);
    let summary = bake(data, opts, out, &|done| bar.set_position(done - ids.start))
        .with_context(|| format!("baking {}", out.display()))?;
    bar.finish_and_clear();
    Ok(summary)
}

/// `crowdpatch bake`.
pub(crate) fn bake_library(data: &DataSet, args: BakeArgs) -> Result<ExitCode> {
    let BakeArgs { template, count, seed, out, period, threads, step, shard, json } = args;
    // --period and --step are in range (clap checked them); their grid is checked too,
    // before any file is created.
    let mut opts = BakeOptions::new(&template, count, seed, period);
    opts.threads = threads;
    opts.config.step = step;
    opts.shard = shard;
    let summary = run_bake(data, &opts, &out, json)?;
    if json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!("{summary}");
    }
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

/// Verifies every patch of a library, printing its problems; returns whether all were fit.
fn verify_library(library: &Path, all: bool) -> Result<bool> {
    let bar = std::cell::RefCell::new(ProgressBar::hidden());
    let audit = audit_library(
        library,
        all,
        &mut |audit, count| {
            if !audit.has_checksums {
                println!(
                    "{}: schema version {} has no patch checksums: flipped bits that still decode cannot be detected; bake the library again to add them",
                    library.display(),
                    audit.schema_version
                );
            }
            *bar.borrow_mut() = progress(count, "verifying", "patches", false);
        },
        &mut || bar.borrow().inc(1),
        &mut |line| bar.borrow().suspend(|| println!("{line}")),
    )?; // the library's error names the file
    bar.borrow().finish_and_clear();
    println!("{}: {audit}", library.display());
    Ok(audit.is_clean())
}

/// `crowdpatch verify`.
pub(crate) fn verify(args: VerifyArgs) -> Result<ExitCode> {
    Ok(if verify_library(&args.library, args.all)? { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// `crowdpatch inspect`.
pub(crate) fn inspect(args: InspectArgs) -> Result<ExitCode> {
    let InspectArgs { library, patch, list, svg } = args;
    if let Some(path) = &svg {
        check_output(path, FileKind::Other, &[library.as_path()], false)?;
    }
    let store = LibraryStore::open_read_only(&library)?;
    if list {
        // The rows' columns only: listing reads no blob (verify checks them).
        let entries = store.list()?;
        for e in &entries {
            println!("patch {}: template `{}`, {:.1} walkers present, key {}", e.id, e.template, e.walkers, e.key);
        }
        println!("{}: {} patches", library.display(), entries.len());
        return Ok(ExitCode::SUCCESS);
    }
    let Some(id) = patch else { bail!("give --patch ID or --list") };
    let p = store.get(id)?;
    // The library's one fitness check, as verify and export apply it.
    let check = store.check(&p);
    println!("{}", patch_description(id, &p, &check));
    if let Some(path) = svg {
        write_atomic(&path, patch_svg(&p, &format!("{} patch {id}", p.template)).as_bytes())?;
        println!("drew {}", path.display());
    }
    Ok(if check.is_fit() { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// `crowdpatch merge`.
pub(crate) fn merge_shards(args: MergeArgs) -> Result<ExitCode> {
    let MergeArgs { shards, out, json } = args;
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

/// `ids` without repeats, in the order first given; every id of `store` when empty.
fn chosen_ids(store: &LibraryStore, ids: Vec<u64>) -> Result<Vec<u64>> {
    if ids.is_empty() {
        return Ok(store.ids()?);
    }
    let mut seen = std::collections::HashSet::new();
    Ok(ids.into_iter().filter(|id| seen.insert(*id)).collect())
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

/// `crowdpatch export`.
pub(crate) fn export(args: ExportArgs) -> Result<ExitCode> {
    let ExportArgs { library, out, sample_dt, patch, format, seconds } = args;
    check_seconds(format, seconds, sample_dt)?;
    check_output(&out, FileKind::Other, &[library.as_path()], false)?;
    let store = LibraryStore::open_read_only(&library)?;
    let ids = chosen_ids(&store, patch)?;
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

/// This build's identity for the patch and impostor caches: a hash of the running executable (any rebuild
/// gets a new one, so a cache never outlives the code that generated it).
pub(crate) fn build_identity() -> Result<String> {
    let exe = std::env::current_exe().context("finding the running executable")?;
    let bytes = std::fs::read(&exe).with_context(|| format!("reading {}", exe.display()))?;
    Ok(format!("{:08x}-{}", crc32fast::hash(&bytes), bytes.len()))
}

/// Where the street's patches persist between runs.
#[derive(Clone, Copy)]
pub(crate) enum PatchStore<'a> {
    /// Nowhere (`--no-library`).
    Memory,
    /// In this file (`--library FILE`).
    File(&'a Path),
    /// In the user's cache folder, one file per world (the default).
    UserCache,
}

impl StreetArgs {
    /// Where `--library` / `--no-library` say the patches persist.
    pub(crate) fn store(&self) -> PatchStore<'_> {
        match (&self.library, self.no_library) {
            (Some(path), _) => PatchStore::File(path),
            (None, true) => PatchStore::Memory,
            (None, false) => PatchStore::UserCache,
        }
    }
}

/// The street's patch library: in memory, or backed by a cache file (see [`PatchStore`]).
pub(crate) fn patch_library(layout: &StreetLayout, store: PatchStore<'_>, quiet: bool) -> Result<Arc<PatchLibrary>> {
    use crowdpatch::world::{CacheOpen, PatchCache, cache_identity, default_cache_path};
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
/// `window::open_street`).
pub(crate) fn street_headless(data: DataSet, args: StreetArgs) -> Result<ExitCode> {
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

/// Builds the city of `map` behind a progress bar of its cells (the window's and
/// `city --out`'s one pipeline).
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
/// `window::open_city`).
pub(crate) fn city_file(data: &DataSet, args: CityArgs, out: &Path) -> Result<ExitCode> {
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
    let journal = crowdpatch::world::CityJournal::path_for(out);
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

/// `crowdpatch export-gltf`.
pub(crate) fn export_gltf(data: DataSet, args: ExportGltfArgs) -> Result<ExitCode> {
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
            let assets = crowdpatch::crowd::assets::AssetDb::open_or_build(&db)?.assets;
            crowdpatch::crowd::write_glb_skinned(&placed, &opts, &assets, behaviour, lod.unwrap_or(2), &mut file)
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
    use crowdpatch::crowd::assets::{AssetDb, write_template_glb};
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
pub(crate) fn import_human(args: crate::args::ImportHumanArgs) -> Result<ExitCode> {
    use crate::args::KindArg;
    use crowdpatch::crowd::assets::{AssetDb, HumanKind, ImportRecord, RigMapping, import_human, keep_import};
    let crate::args::ImportHumanArgs { file, name, kind, rig, db } = args;
    let name = match name {
        Some(n) => n,
        None => file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
    };
    if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-') {
        bail!("the template name {name:?} must be letters, digits, '_' or '-'; give one with --name");
    }
    let kind = match kind {
        KindArg::Man => HumanKind::Man,
        KindArg::Woman => HumanKind::Woman,
        KindArg::Child => HumanKind::Child,
    };
    if HumanKind::ALL.iter().any(|k| k.name() == name) {
        bail!("{name} is a built-in template; give the character another --name");
    }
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
pub(crate) fn export_world(data: DataSet, args: ExportWorldArgs) -> Result<ExitCode> {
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
