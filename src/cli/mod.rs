//! The command line's layer, the top of the ladder (core → GPU → window → command line): the
//! declared commands and flags ([`Cli`], each range from [`crate::limits`]), and one function
//! per command that does its work and prints its result, with progress on stderr. The
//! binary only parses, calls one of them and turns an error into one line and exit 2; it
//! also runs the one child process (`xvfb-run`, for `report street`), since the library
//! spawns none. As rustup keeps its `cli` in its library, this layer is here so that tests
//! call a command in-process.
//!
//! The rules a command applies belong to the module owning their data (what a library
//! accepts to `library`, how a city is built to `world`, the headless verdict to `world`,
//! report text to `report`); here are the flags' meaning, progress bars and exit codes.
//!
//! Its files (private; what the binary needs is re-exported here):
//! * `args`, `report_args`: the commands and their flags (clap derive); `flag_parsers`: the
//!   range-checked value parsers.
//! * `library_commands`: `demo`, `bake`, `merge`, `verify`, `inspect`, `export`.
//! * `world_commands`: `street --headless`, `city --out`, `export-world`, `export-gltf`,
//!   `import-human`.
//! * `reports`: `report <kind>` (`report_*`).
//! * `window` (features `render`, `window`): `render`, the street and the city in a window.

mod args;
mod console;
mod error;
mod flag_parsers;
mod library_commands;
mod report_args;
mod reports;
#[cfg(feature = "render")]
mod window;
mod world_commands;

use std::path::Path;

#[cfg(feature = "render")]
pub use args::RenderArgs;
#[cfg(feature = "window")]
pub use args::WindowArgs;
pub use args::{
    BakeArgs, CityArgs, Cli, Command, DemoArgs, ExportArgs, ExportFormat, ExportGltfArgs, ExportWorldArgs,
    ImportHumanArgs, InspectArgs, KindArg, MergeArgs, StreetArgs, VerifyArgs, WorldSource,
};
pub use console::{STARTED, progress, spinner};
pub use error::{CommandError, Context, Result};
pub use flag_parsers::{f64_in, whole};
pub use library_commands::{bake_library, demo, export, inspect, merge_shards, verify};
pub use report_args::{
    ReportAccuracyArgs, ReportArgs, ReportAssetsArgs, ReportCityScaleArgs, ReportIndexArgs, ReportKind,
    ReportRealismArgs, ReportWorldArgs,
};
#[cfg(feature = "render")]
pub use report_args::{ReportRenderArgs, ReportStreetArgs};
pub use reports::{
    report_accuracy, report_all, report_assets, report_city_scale, report_index, report_realism, report_world,
};
#[cfg(feature = "render")]
pub use reports::{report_render, report_street};
#[cfg(feature = "render")]
pub use window::render;
#[cfg(feature = "window")]
pub use window::{open_city, open_street};
pub use world_commands::{PatchStore, city_file, export_gltf, export_world, import_human, street_headless};

use crate::template::DataSet;

/// The data set of `--data DIR`, or the embedded one.
///
/// # Errors
/// A file of `dir` that does not load, with its path.
pub fn load_data(dir: Option<&Path>) -> Result<DataSet> {
    match dir {
        Some(d) => DataSet::load_dir(d).with_context(|| format!("loading data from {}", d.display())),
        None => DataSet::embedded().context("loading the embedded data"),
    }
}

/// The arguments of `args` (the program's name first); the window's flags before a command
/// are refused (they belong after the command that opens a window: `crowdpatch city --map F
/// --width 640`).
///
/// # Errors
/// clap's error: usage, `--help`, `--version`, or a value out of its range.
pub fn parse<I, T>(args: I) -> std::result::Result<Cli, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    use clap::{CommandFactory, FromArgMatches};
    let matches = Cli::command().try_get_matches_from(args)?;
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
