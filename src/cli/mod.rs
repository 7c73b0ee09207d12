//! The command line's layer, the top of the ladder (core → GPU → window → command line): the
//! declared commands and flags ([`Cli`], each range from [`crate::limits`]), and one function
//! per command that does its work and prints its result, with progress on stderr. The
//! binary only parses, calls one of them and turns an error into one line and exit 2; it
//! also runs the one child process (`xvfb-run`, for `report street`), since the library
//! spawns none. As rustup keeps its `cli` in its library, this layer is here so that every
//! command is library code with a typed error (and its declarations testable in-process).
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
pub use console::STARTED;
pub use error::{CommandError, Result};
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
pub use window::render_scene;
#[cfg(feature = "window")]
pub use window::{city_window, street_window};
pub use world_commands::{PatchStore, city_file, export_gltf, export_world, import_human, street_headless};

use crate::template::DataSet;
use error::Context;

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

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::Cli;

    /// Every subcommand, nested ones too, with its path (`report accuracy`).
    fn subcommands(cmd: &clap::Command, path: &str, out: &mut Vec<(String, clap::Command)>) {
        for sub in cmd.get_subcommands() {
            let name = format!("{path} {}", sub.get_name()).trim().to_owned();
            out.push((name.clone(), sub.clone()));
            subcommands(sub, &name, out);
        }
    }

    #[test]
    fn the_declarations_are_consistent_and_every_option_says_what_it_is() {
        Cli::command().debug_assert();
        let mut all = Vec::new();
        subcommands(&Cli::command(), "", &mut all);
        // 12 commands and 6 report kinds, and with `render` the `render`, `report render` and
        // `report street` commands: a walk that missed some would check nothing there.
        let expected = if cfg!(feature = "render") { 21 } else { 18 };
        assert!(all.len() >= expected, "only {} subcommands found, {expected} expected", all.len());
        for (name, cmd) in &all {
            for arg in cmd.get_arguments() {
                let id = arg.get_id().as_str();
                if id == "help" || id == "version" {
                    continue;
                }
                assert!(arg.get_help().is_some(), "`crowdpatch {name}`: --{id} has no help text");
            }
        }
    }

    #[cfg(feature = "window")]
    #[test]
    fn only_the_commands_that_open_a_window_take_the_window_options() {
        let mut all = Vec::new();
        subcommands(&Cli::command(), "", &mut all);
        for (name, cmd) in &all {
            let has = |flag: &str| cmd.get_arguments().any(|a| a.get_long() == Some(flag));
            let windowed = matches!(name.as_str(), "street" | "city");
            for flag in ["screenshot-after", "mix", "frames-json", "lod-debug-colours"] {
                assert_eq!(has(flag), windowed, "`crowdpatch {name} --help` and --{flag}");
            }
        }
        // Given before a command, a window option is refused, naming where it goes.
        let e = super::parse([
            "crowdpatch",
            "--width",
            "640",
            "export-world",
            "--street",
            "--from",
            "0",
            "--to",
            "8",
            "--out",
            "a.json",
        ])
        .err()
        .unwrap();
        assert!(e.to_string().contains("--width is a window option: give it after `export-world`"), "{e}");
        // After `city`, it is the city window's.
        let cli = super::parse(["crowdpatch", "city", "--map", "m.geojson", "--width", "640"]).unwrap();
        let Some(super::Command::City(city)) = cli.command else { panic!("not parsed as `city`") };
        assert_eq!(city.window.width, 640);
    }
}
