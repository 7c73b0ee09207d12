//! The crowdpatch command line: bake, verify, inspect and export patch libraries, walk the
//! endless street, build cities, render, and measure what accuracy costs. This file parses
//! the arguments, hands each command to its one function of [`crowdpatch::cli`] (which
//! prints its result) and turns an error into one line and exit status 2. It also runs the
//! real window of `report street` under `xvfb-run`: the library spawns no process.

use std::path::Path;
#[cfg(feature = "render")]
use std::path::PathBuf;
use std::process::ExitCode;

#[cfg(feature = "render")]
use anyhow::Context;
use anyhow::Result;

use crowdpatch::cli::{self, Command, ReportArgs, ReportKind};
use crowdpatch::output::{FileKind, check_output};
use crowdpatch::template::DataSet;

fn run() -> Result<ExitCode> {
    let cli = match cli::parse(std::env::args_os()) {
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
    let data = cli::load_data(cli.data.as_deref())?;
    let Some(command) = cli.command else {
        #[cfg(feature = "window")]
        return Ok(cli::street_window(&cli.window, data, None, 1, 0, cli::PatchStore::UserCache)?);
        #[cfg(not(feature = "window"))]
        anyhow::bail!("this build has no window (feature `window`); see `crowdpatch --help` for the headless commands");
    };
    Ok(match command {
        Command::Demo(a) => cli::demo(&data, a)?,
        Command::Bake(a) => cli::bake_library(&data, a)?,
        Command::Verify(a) => cli::verify(a)?,
        Command::Inspect(a) => cli::inspect(a)?,
        Command::Merge(a) => cli::merge_shards(a)?,
        Command::Export(a) => cli::export(a)?,
        Command::Street(a) => return street(data, a),
        Command::City(a) => match a.out.clone() {
            Some(out) => cli::city_file(&data, a, &out)?,
            #[cfg(feature = "window")]
            None => cli::city_window(data, a)?,
            #[cfg(not(feature = "window"))]
            None => {
                anyhow::bail!("this build has no window (feature `window`); give --out city.db to build the city file")
            }
        },
        Command::ExportGltf(a) => cli::export_gltf(data, a)?,
        Command::ImportHuman(a) => cli::import_human(a)?,
        Command::ExportWorld(a) => cli::export_world(data, a)?,
        #[cfg(feature = "render")]
        Command::Render(a) => cli::render_scene(a)?,
        Command::Report(ReportArgs { what }) => return report(data, what),
    })
}

/// `crowdpatch street`: headless, or in the window.
fn street(data: DataSet, a: cli::StreetArgs) -> Result<ExitCode> {
    if let Some(path) = &a.library {
        let inputs: Vec<&Path> = a.recipe.iter().map(std::path::PathBuf::as_path).collect();
        check_output(path, FileKind::Cache, &inputs, false)?;
    }
    if a.headless {
        return Ok(cli::street_headless(data, a)?);
    }
    #[cfg(feature = "window")]
    return Ok(cli::street_window(&a.window, data, a.recipe.as_deref(), a.seed, a.threads, a.store())?);
    #[cfg(not(feature = "window"))]
    anyhow::bail!("this build has no window (feature `window`); run `crowdpatch street --headless`");
}

/// `crowdpatch report [kind]`.
fn report(data: DataSet, what: Option<ReportKind>) -> Result<ExitCode> {
    Ok(match what {
        #[cfg(feature = "render")]
        None => {
            let exe = std::env::current_exe().context("locating this executable")?;
            cli::report_all(data, window_runner(&exe, &mut xvfb_window(exe.clone())))?
        }
        #[cfg(not(feature = "render"))]
        None => cli::report_all(data)?,
        #[cfg(feature = "render")]
        Some(ReportKind::Render(a)) => cli::report_render(a)?,
        Some(ReportKind::Assets(a)) => cli::report_assets(a)?,
        Some(ReportKind::World(a)) => cli::report_world(&data, a)?,
        Some(ReportKind::CityScale(a)) => cli::report_city_scale(&data, a)?,
        Some(ReportKind::Realism(a)) => cli::report_realism(data, a)?,
        Some(ReportKind::Accuracy(a)) => cli::report_accuracy(&data, a)?,
        #[cfg(feature = "render")]
        Some(ReportKind::Street(a)) => {
            let exe = std::env::current_exe().context("locating this executable")?;
            cli::report_street(data, a, window_runner(&exe, &mut xvfb_window(exe.clone())))?
        }
        Some(ReportKind::Index(a)) => cli::report_index(&a.out)?,
    })
}

/// How `report street` runs the real window here: by `launch`, or not at all when there is
/// no `xvfb-run` (the report says why).
#[cfg(feature = "render")]
fn window_runner<'a>(
    exe: &Path,
    launch: &'a mut dyn FnMut(&crowdpatch::app::WindowJob<'_>) -> Result<String, String>,
) -> crowdpatch::app::WindowRunner<'a> {
    use crowdpatch::app::WindowRunner;
    if which("xvfb-run").is_none() {
        WindowRunner::Unavailable(format!("`xvfb-run` not found; {} not run in a window", exe.display()))
    } else {
        WindowRunner::Run(launch)
    }
}

/// Runs this executable's window for one job of `report street`, under `xvfb-run` with a
/// screen of the job's size; returns what the window printed.
#[cfg(feature = "render")]
fn xvfb_window(exe: PathBuf) -> impl FnMut(&crowdpatch::app::WindowJob<'_>) -> Result<String, String> {
    move |job| {
        let (w, h) = job.size;
        let out = std::process::Command::new("xvfb-run")
            .args(["-a", "-s", &format!("-screen 0 {w}x{h}x24")])
            .arg(&exe)
            .args(["--width", &w.to_string(), "--height", &h.to_string()])
            .arg("--settings")
            .arg(job.settings)
            .arg("--script")
            .arg(job.script)
            .arg("--assets")
            .arg(job.assets)
            .env(crowdpatch::app::STATS_ENV, job.stats)
            .output()
            .map_err(|e| format!("running the window: {e}"))?;
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        if !out.status.success() {
            let stderr = String::from_utf8_lossy(&out.stderr);
            return Err(format!("the window failed ({}): {stdout}{stderr}", out.status));
        }
        Ok(stdout)
    }
}

/// The first `program` on `PATH`.
#[cfg(feature = "render")]
fn which(program: &str) -> Option<PathBuf> {
    std::env::var_os("PATH")?.to_str()?.split(':').map(|d| Path::new(d).join(program)).find(|p| p.is_file())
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
    cli::STARTED.get_or_init(std::time::Instant::now);
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_line(&e));
            ExitCode::from(2)
        }
    }
}
