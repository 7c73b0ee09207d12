//! The crowdpatch command line: bake, verify, inspect and export patch libraries, and
//! measure what accuracy costs.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use crowdpatch::export::{export_document, patch_svg};
use crowdpatch::library::{BakeOptions, BakeSummary, LibraryStore, bake};
use crowdpatch::patch::verify;
use crowdpatch::report::{
    AccuracyOptions, accuracy_markdown, crowd_markdown, crowd_statistics, plot_accuracy, run_accuracy,
};
use crowdpatch::template::DataSet;

#[derive(Parser)]
#[command(name = "crowdpatch", version, about = "Crowd patches: periodic crowds for infinite worlds")]
struct Cli {
    /// Read patterns/ and templates/ from this folder instead of the embedded defaults.
    #[arg(long, global = true)]
    data: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bake, verify and draw a small demo library: the whole pipeline, no set-up.
    Demo {
        /// Folder for demo.db, the SVG drawings and the export.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Patches per template.
        #[arg(long, default_value_t = 8)]
        count: u64,
    },
    /// Generate a patch library offline (parallel, deterministic, resumable).
    Bake {
        #[arg(long)]
        template: String,
        #[arg(long)]
        count: u64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
        /// Period π in seconds.
        #[arg(long, default_value_t = 10.0)]
        period: f64,
        /// Worker threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Phase-grid step of the collision avoidance, seconds.
        #[arg(long, default_value_t = 0.1)]
        step: f64,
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
    /// Describe one patch and draw it as SVG (like the book's Fig. 7.11).
    Inspect {
        library: PathBuf,
        #[arg(long)]
        patch: u64,
        #[arg(long)]
        svg: Option<PathBuf>,
    },
    /// Export patches as JSON (schema `crowdpatch-export` v1, see the README).
    Export {
        library: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Sampling step of trajectories, seconds.
        #[arg(long, default_value_t = 0.05)]
        sample_dt: f64,
        /// Export only these patch ids (default: all).
        #[arg(long)]
        patch: Vec<u64>,
    },
    /// Measure accuracy against time.
    Report {
        #[command(subcommand)]
        what: ReportKind,
    },
}

#[derive(Subcommand)]
enum ReportKind {
    /// Sweep the phase-grid step and the iteration cap of collision avoidance.
    Accuracy {
        #[arg(long, default_value = "street")]
        template: String,
        #[arg(long, default_value_t = 40)]
        patches: usize,
        /// Folder for accuracy.md and accuracy.png.
        #[arg(long, default_value = "report")]
        out: PathBuf,
    },
}

fn load_data(dir: Option<&Path>) -> Result<DataSet> {
    match dir {
        Some(d) => DataSet::load_dir(d).with_context(|| format!("loading data from {}", d.display())),
        None => DataSet::embedded().context("loading the embedded data"),
    }
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a rename, so a
/// crash never leaves half a file where a good one was.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = path.with_extension("tmp~");
    let mut f = std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    f.write_all(bytes).and_then(|()| f.sync_all()).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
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
    println!(
        "generation time per patch: median {:.2} ms, p99 {:.2} ms, mean {:.2} ms, max {:.2} ms",
        s.ms_median, s.ms_p99, s.ms_mean, s.ms_max
    );
    println!(
        "walkers present per patch: {:.1} on average; rejected draws: {}; failed ids: {}; file: {} bytes",
        s.walkers_present_mean, s.rejected_draws, s.failed, s.file_bytes
    );
    for (kind, n) in &s.rejections {
        println!("  rejected {n} × {kind}");
    }
    Ok(())
}

fn run_bake(data: &DataSet, opts: &BakeOptions, out: &Path, quiet: bool) -> Result<BakeSummary> {
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(opts.count) };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} patches, {per_sec}, eta {eta}")
            .expect("a valid progress template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("baking {}", opts.template));
    let summary =
        bake(data, opts, out, &|done| bar.set_position(done)).with_context(|| format!("baking {}", out.display()))?;
    bar.finish_and_clear();
    Ok(summary)
}

/// Verifies every patch of a library; returns (patches, patches with violations).
fn run_verify(library: &Path, all: bool) -> Result<(u64, u64)> {
    let store = LibraryStore::open_read_only(library).with_context(|| format!("opening {}", library.display()))?;
    let (mut total, mut bad) = (0u64, 0u64);
    let mut worst_gap = f64::INFINITY;
    let meta = store.meta().clone();
    let grid = crowdpatch::time::PhaseGrid::with_step(meta.period, meta.config.step);
    store
        .for_each(|id, patch| {
            total += 1;
            match patch {
                Ok(p) => {
                    // A patch is checked against the library's settings, not only its own.
                    if p.template != meta.template || p.grid != grid || p.limits != meta.config.limits {
                        bad += 1;
                        println!(
                            "patch {id}: template `{}`, grid {:?}, limits {:?} differ from the library's (`{}`, {grid:?}, {:?})",
                            p.template, p.grid, p.limits, meta.template, meta.config.limits
                        );
                        return;
                    }
                    let report = verify(&p);
                    worst_gap = worst_gap.min(report.stats.min_walker_distance);
                    if !report.is_ok() {
                        bad += 1;
                        let shown = if all { report.violations.len() } else { 1 };
                        for v in report.violations.iter().take(shown) {
                            println!("patch {id}: {v}");
                        }
                    }
                }
                Err(e) => {
                    bad += 1;
                    println!("patch {id}: {e}");
                }
            }
        })
        .with_context(|| format!("reading {}", library.display()))?;
    println!(
        "{}: {total} patches verified, {bad} with violations; closest walkers {:.3} m apart",
        library.display(),
        worst_gap
    );
    Ok((total, bad))
}

fn run() -> Result<ExitCode> {
    let cli = Cli::parse();
    let data = load_data(cli.data.as_deref())?;
    match cli.command {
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
        Command::Bake { template, count, seed, out, period, threads, step, json } => {
            if !(period.is_finite() && period > 0.0) {
                bail!("--period {period} must be a positive number of seconds");
            }
            let mut opts = BakeOptions::new(&template, count, seed, period);
            opts.threads = threads;
            opts.config.step = step;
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
        Command::Inspect { library, patch, svg } => {
            let store =
                LibraryStore::open_read_only(&library).with_context(|| format!("opening {}", library.display()))?;
            let p = store.get(patch).with_context(|| format!("reading patch {patch} of {}", library.display()))?;
            let report = verify(&p);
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
            println!(
                "  verify: {} violations; closest walkers {:.3} m; speeds {:.2}–{:.2} m/s; max acceleration {:.2} m/s²",
                report.violations.len(),
                report.stats.min_walker_distance,
                report.stats.min_speed,
                report.stats.max_speed,
                report.stats.max_acceleration
            );
            if let Some(path) = svg {
                write_atomic(&path, patch_svg(&p, &format!("{} patch {patch}", p.template)).as_bytes())?;
                println!("drew {}", path.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Export { library, out, sample_dt, patch } => {
            if !(sample_dt.is_finite() && (1e-3..=60.0).contains(&sample_dt)) {
                bail!("--sample-dt {sample_dt} must be between 0.001 and 60 seconds");
            }
            let store =
                LibraryStore::open_read_only(&library).with_context(|| format!("opening {}", library.display()))?;
            let ids = if patch.is_empty() { store.ids()? } else { patch };
            let mut patches = Vec::with_capacity(ids.len());
            for id in ids {
                let p = store.get(id).with_context(|| format!("reading patch {id} of {}", library.display()))?;
                if let Some(v) = verify(&p).violations.first() {
                    bail!(
                        "patch {id} of {} fails verification ({v}); run `crowdpatch verify` on it",
                        library.display()
                    );
                }
                patches.push((id, p));
            }
            let meta = store.meta();
            let doc = export_document(meta.period, &meta.config.limits, &patches, sample_dt);
            write_atomic(&out, serde_json::to_string(&doc)?.as_bytes())?;
            println!("exported {} patches to {}", patches.len(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Report { what: ReportKind::Accuracy { template, patches, out } } => {
            let opts = AccuracyOptions { template, patches, ..AccuracyOptions::default() };
            eprintln!("measuring {} configurations × {} patches…", opts.steps.len() * opts.caps.len(), opts.patches);
            let rows = run_accuracy(&data, &opts).map_err(anyhow::Error::msg)?;
            let mut md = accuracy_markdown(&rows, &opts);
            let mut crowd = Vec::new();
            for t in ["street", "street_dense", "crossing", "building", "plaza"] {
                crowd.push(crowd_statistics(&data, t, patches, opts.seed, opts.period).map_err(anyhow::Error::msg)?);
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
            println!("{md}");
            println!("wrote {} and {}", out.join("accuracy.md").display(), png.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
