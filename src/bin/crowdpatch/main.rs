//! The crowdpatch command line: bake, verify, inspect and export patch libraries, walk the
//! endless street, build cities, render, and measure what accuracy costs. This file parses
//! the arguments and hands each command to its function (`commands`, `reports`, `window`),
//! each one library call whose result it prints.

mod args;
mod commands;
mod reports;
#[cfg(feature = "render")]
mod window;

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};

use crowdpatch::output::{FileKind, check_output};
use crowdpatch::template::DataSet;

use args::{Cli, Command, ReportArgs, ReportKind};

fn load_data(dir: Option<&Path>) -> Result<DataSet> {
    match dir {
        Some(d) => DataSet::load_dir(d).with_context(|| format!("loading data from {}", d.display())),
        None => DataSet::embedded().context("loading the embedded data"),
    }
}

/// The arguments; the window's flags before a command are refused (they belong after the
/// command that opens a window: `crowdpatch city --map F --width 640`).
fn parse() -> std::result::Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    let matches = Cli::command().try_get_matches()?;
    #[cfg(feature = "window")]
    if let Some((name, _)) = matches.subcommand() {
        use clap::parser::ValueSource;
        let window_ids = <args::WindowArgs as clap::Args>::augment_args(clap::Command::new("window"));
        for arg in window_ids.get_arguments() {
            if matches.value_source(arg.get_id().as_str()) == Some(ValueSource::CommandLine) {
                let flag = arg.get_long().unwrap_or_default();
                return Err(Cli::command().error(
                    clap::error::ErrorKind::ArgumentConflict,
                    format!(
                        "--{flag} is a window option: give it after `{name}`, e.g. `crowdpatch {name} … --{flag} …`"
                    ),
                ));
            }
        }
    }
    Cli::from_arg_matches(&matches)
}

fn run() -> Result<ExitCode> {
    let cli = match parse() {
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
    let data = load_data(cli.data.as_deref())?;
    let Some(command) = cli.command else {
        #[cfg(feature = "window")]
        return window::open_street(&cli.window, data, None, 1, 0, commands::PatchStore::UserCache);
        #[cfg(not(feature = "window"))]
        anyhow::bail!("this build has no window (feature `window`); see `crowdpatch --help` for the headless commands");
    };
    match command {
        Command::Demo(a) => commands::demo(&data, a),
        Command::Bake(a) => commands::bake_library(&data, a),
        Command::Verify(a) => commands::verify(a),
        Command::Inspect(a) => commands::inspect(a),
        Command::Merge(a) => commands::merge_shards(a),
        Command::Export(a) => commands::export(a),
        Command::Street(a) => street(data, a),
        Command::City(a) => match a.out.clone() {
            Some(out) => commands::city_file(&data, a, &out),
            #[cfg(feature = "window")]
            None => window::open_city(data, a),
            #[cfg(not(feature = "window"))]
            None => {
                anyhow::bail!("this build has no window (feature `window`); give --out city.db to build the city file")
            }
        },
        Command::ExportGltf(a) => commands::export_gltf(data, a),
        Command::ImportHuman(a) => commands::import_human(a),
        Command::ExportWorld(a) => commands::export_world(data, a),
        #[cfg(feature = "render")]
        Command::Render(a) => window::render(a),
        Command::Report(ReportArgs { what }) => report(data, what),
    }
}

/// `crowdpatch street`: headless, or in the window.
fn street(data: DataSet, a: args::StreetArgs) -> Result<ExitCode> {
    if let Some(path) = &a.library {
        let inputs: Vec<&Path> = a.recipe.iter().map(std::path::PathBuf::as_path).collect();
        check_output(path, FileKind::Cache, &inputs, false)?;
    }
    if a.headless {
        return commands::street_headless(data, a);
    }
    #[cfg(feature = "window")]
    return window::open_street(&a.window, data, a.recipe.as_deref(), a.seed, a.threads, a.store());
    #[cfg(not(feature = "window"))]
    anyhow::bail!("this build has no window (feature `window`); run `crowdpatch street --headless`");
}

/// `crowdpatch report [kind]`.
fn report(data: DataSet, what: Option<ReportKind>) -> Result<ExitCode> {
    match what {
        None => reports::all(data),
        #[cfg(feature = "render")]
        Some(ReportKind::Render(a)) => reports::render(a),
        Some(ReportKind::Assets(a)) => reports::assets(a),
        Some(ReportKind::World(a)) => reports::world(&data, a),
        Some(ReportKind::CityScale(a)) => reports::city_scale(&data, a),
        Some(ReportKind::Realism(a)) => reports::realism(data, a),
        Some(ReportKind::Accuracy(a)) => reports::accuracy(&data, a),
        #[cfg(feature = "render")]
        Some(ReportKind::Street(a)) => reports::street(data, a),
        Some(ReportKind::Index(a)) => reports::index(&a.out),
    }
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

/// When the program started (the window's time to first frame is measured from it).
pub(crate) static STARTED: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();

fn main() -> ExitCode {
    STARTED.get_or_init(std::time::Instant::now);
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_line(&e));
            ExitCode::from(2)
        }
    }
}
