//! The commands on patch libraries: `demo`, `bake`, `merge`, `verify`, `inspect`, `export`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use indicatif::ProgressBar;

use super::console::progress;
use super::error::{Context, Result, bail};
use crate::export::{ExportStream, patch_svg};
use crate::library::{BakeOptions, BakeSummary, LibraryStore, audit_library, bake, merge};
use crate::output::{FileKind, OutputFile, check_output, write_atomic};
use crate::report::patch_description;
use crate::template::DataSet;
use crate::world::{Placed, RecordingFormat, RecordingOptions, gallery, write_recording};

use super::args::{BakeArgs, DemoArgs, ExportArgs, ExportFormat, InspectArgs, MergeArgs, VerifyArgs};

/// `crowdpatch demo`: bake, verify and draw a small library of each of four templates.
pub fn demo(data: &DataSet, args: DemoArgs) -> Result<ExitCode> {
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
pub fn bake_library(data: &DataSet, args: BakeArgs) -> Result<ExitCode> {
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
            crate::library::MAX_DRAWS,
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
pub fn verify(args: VerifyArgs) -> Result<ExitCode> {
    Ok(if verify_library(&args.library, args.all)? { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// `crowdpatch inspect`.
pub fn inspect(args: InspectArgs) -> Result<ExitCode> {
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
pub fn merge_shards(args: MergeArgs) -> Result<ExitCode> {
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
pub(crate) fn chosen_ids(store: &LibraryStore, ids: Vec<u64>) -> Result<Vec<u64>> {
    if ids.is_empty() {
        return Ok(store.ids()?);
    }
    let mut seen = std::collections::HashSet::new();
    Ok(ids.into_iter().filter(|id| seen.insert(*id)).collect())
}

/// Patches `ids` of `store`, each checked as `crowdpatch verify` checks it, laid side by side
/// ([`gallery`]); an empty selection is an error.
pub(crate) fn library_gallery(store: &LibraryStore, ids: &[u64]) -> Result<Vec<Placed>> {
    let patches = ids.iter().map(|&id| Ok((id, Arc::new(store.get_fit(id)?)))).collect::<Result<Vec<_>>>()?;
    if patches.is_empty() {
        bail!("{} holds no patch to export", store.path().display());
    }
    Ok(gallery(patches))
}

/// `--seconds` only means something for a trajectory file; a recording too long for its
/// frame step is refused before any work.
pub(crate) fn check_seconds(format: ExportFormat, seconds: Option<f64>, frame_dt: f64) -> Result<()> {
    let Some(duration) = seconds else { return Ok(()) };
    if format == ExportFormat::Json {
        bail!("--seconds sets the recorded time of a trajectory file: add --format csv or --format jsonl");
    }
    RecordingOptions { frame_dt, duration, start: 0.0 }.frames()?;
    Ok(())
}

/// Writes the trajectory file of `placed` to `out` (atomically), `seconds` long (default:
/// one period), a frame every `frame_dt`; `done` runs before the summary is printed.
pub(crate) fn record(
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
pub fn export(args: ExportArgs) -> Result<ExitCode> {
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
