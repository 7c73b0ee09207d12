//! `crowdpatch report <kind>`: each measurement run by its library function, its page and
//! plot written by `crate::report`'s one page writer, its tables printed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use super::error::{Context, Result};

use crate::crowd::assets::AssetDb;
use crate::output::write_atomic;
use crate::report::{
    AccuracyOptions, RealismOptions, ReportPage, WorldReportOptions, accuracy_markdown, city_row, crowd_markdown,
    crowd_statistics, library_row, plot_accuracy, plot_panels, realism_markdown, realism_panels, run_accuracy,
    run_world_report, street_row, world_markdown, world_panels, write_page, write_report_index,
};
use crate::report::{assets_markdown, assets_report};
use crate::template::DataSet;

use super::report_args::{
    ReportAccuracyArgs, ReportAssetsArgs, ReportCityScaleArgs, ReportRealismArgs, ReportWorldArgs,
};
#[cfg(feature = "render")]
use super::report_args::{ReportRenderArgs, ReportStreetArgs};

/// `report render`.
#[cfg(feature = "render")]
pub fn report_render(args: ReportRenderArgs) -> Result<ExitCode> {
    use crate::render::{RenderReportOptions, attach_storage, render_markdown, render_panels, run_render_report};
    let ReportRenderArgs { width, height, counts, frames, compute_skinning, db, out, images } = args;
    // Each count is in 1..=1000000 (clap checked them); how many there are is checked here.
    if !(1..=16).contains(&counts.len()) {
        super::error::bail!("--counts: {} crowd sizes given; give 1 to 16, e.g. --counts 200,2000,20000", counts.len());
    }
    let assets = super::window::open_assets(&db)?;
    let storage = assets_report(&AssetDb::open(&db)?).representations;
    let opts = RenderReportOptions {
        width,
        height,
        counts,
        frames,
        skinning: super::window::skinning(compute_skinning),
        images,
        ..RenderReportOptions::default()
    };
    let started = Instant::now();
    let mut report = run_render_report(&assets, &opts, |what| {
        eprintln!("[{:6.1} s] {what}", started.elapsed().as_secs_f64());
    })?;
    attach_storage(&mut report, &storage);
    crate::report::ensure_dir(&out)?;
    let md = render_markdown(&report);
    write_atomic(&out.join("render.md"), md.as_bytes())?;
    write_atomic(&out.join("render.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    plot_panels(&render_panels(&report), &out.join("render.png"))?;
    println!("{md}");
    Ok(ExitCode::SUCCESS)
}

/// `report assets`.
pub fn report_assets(args: ReportAssetsArgs) -> Result<ExitCode> {
    let ReportAssetsArgs { db, out, json } = args;
    if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
        crate::report::ensure_dir(dir)?;
    }
    let built = AssetDb::open_or_build(&db)?;
    // Reopened when just built, so the load time is always in the report.
    let mut report = if built.build_seconds > 0.0 {
        let build_seconds = built.build_seconds;
        let origin = built.origin.clone();
        drop(built);
        let mut r = assets_report(&AssetDb::open(&db)?);
        r.build_seconds = Some(build_seconds);
        r.origin = origin;
        r
    } else {
        assets_report(&built)
    };
    report.db_bytes = std::fs::metadata(&db).map(|m| m.len()).unwrap_or(report.db_bytes);
    let md = assets_markdown(&report);
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{md}");
    }
    if let Some(dir) = out {
        let title = "Virtual humans: the book's Table 7.1 on our data";
        write_page(&dir, &ReportPage { kind: "assets", title, conditions: "", body: &md, plot: false })?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `report world`.
pub fn report_world(data: &DataSet, args: ReportWorldArgs) -> Result<ExitCode> {
    let ReportWorldArgs { distance, out } = args;
    let opts = WorldReportOptions { distance, ..WorldReportOptions::default() };
    eprintln!("flying {distance:.0} m for each of {} variant counts…", opts.variants.len());
    let (variants, views) = run_world_report(data, &opts)?;
    let md = world_markdown(&variants, &views, &opts);
    crate::report::ensure_dir(&out)?;
    let png = out.join("world.png");
    plot_panels(&world_panels(&variants, &views), &png)?;
    let title = "Worlds: what variety and view distance cost";
    let page = write_page(&out, &ReportPage { kind: "world", title, conditions: "", body: &md, plot: true })?;
    println!("{md}");
    println!("wrote {} and {}", page.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `report city-scale`.
pub fn report_city_scale(data: &DataSet, args: ReportCityScaleArgs) -> Result<ExitCode> {
    use crate::report::{CityScaleOptions, city_scale_markdown, run_city_scale, run_grid_reuse};
    let ReportCityScaleArgs { out, json } = args;
    let opts = CityScaleOptions::default();
    let rows = run_city_scale(data, &opts, &|line| eprintln!("{line}…"))?;
    eprintln!("a {0} × {0} grid, with and without reuse…", opts.grid);
    let grid = run_grid_reuse(data, &opts)?;
    let md = city_scale_markdown(&rows, &grid, &opts);
    let title = "The city at scale: streamed and built";
    let page = write_page(&out, &ReportPage { kind: "city-scale", title, conditions: "", body: &md, plot: false })?;
    if json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "districts": rows, "grid": grid }))?);
    }
    println!("{md}");
    println!("wrote {}", page.display());
    Ok(ExitCode::SUCCESS)
}

/// `report realism`.
pub fn report_realism(data: DataSet, args: ReportRealismArgs) -> Result<ExitCode> {
    let ReportRealismArgs { seconds, patches, map, out, json } = args;
    let opts = RealismOptions { seconds, patches, ..RealismOptions::default() };
    let data = std::sync::Arc::new(data);
    eprintln!("watching {patches} library patches, the street and a city for {seconds:.0} s each…");
    let rows = vec![
        library_row(&data, &opts).map_err(super::error::CommandError::Message)?,
        street_row(&data, &opts).map_err(super::error::CommandError::Message)?,
        city_row(&data, &map, &opts)
            .map_err(super::error::CommandError::Message)
            .with_context(|| format!("the city of {}", map.display()))?,
    ];
    let md = realism_markdown(&rows, &opts);
    crate::report::ensure_dir(&out)?;
    let png = out.join("realism.png");
    plot_panels(&realism_panels(&rows), &png)?;
    let title = "Realism: the walkers against real pedestrians";
    let page = write_page(&out, &ReportPage { kind: "realism", title, conditions: "", body: &md, plot: true })?;
    let json_text = serde_json::to_string_pretty(&serde_json::json!({ "rows": rows }))? + "\n";
    write_atomic(&out.join("realism.json"), json_text.as_bytes())?;
    if json {
        print!("{json_text}");
    } else {
        println!("{md}");
    }
    eprintln!("wrote {}, realism.json and {}", page.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `report accuracy`.
pub fn report_accuracy(data: &DataSet, args: ReportAccuracyArgs) -> Result<ExitCode> {
    let ReportAccuracyArgs { template, patches, out, json } = args;
    let opts = AccuracyOptions { template, patches, ..AccuracyOptions::default() };
    eprintln!(
        "measuring {} configurations × {} inputs against a reference at h = {} s…",
        opts.steps.len() * (opts.caps.len() + 1),
        opts.patches,
        opts.reference_step
    );
    let (rows, reference) = run_accuracy(data, &opts).map_err(super::error::CommandError::Message)?;
    let mut md = accuracy_markdown(&rows, &reference, &opts);
    let crowd = crate::report::CROWD_TEMPLATES
        .iter()
        .map(|t| {
            crowd_statistics(data, t, patches, opts.seed, opts.period).map_err(super::error::CommandError::Message)
        })
        .collect::<Result<Vec<_>>>()?;
    if json {
        let value = serde_json::json!({ "rows": rows, "templates": crowd });
        println!("{}", serde_json::to_string_pretty(&value)?);
    }
    md.push('\n');
    md.push_str(&crowd_markdown(&crowd));
    crate::report::ensure_dir(&out)?;
    let png = out.join("accuracy.png");
    plot_accuracy(&rows, &png)?;
    let title = "Accuracy against time";
    let page =
        write_page(&out, &ReportPage { kind: "accuracy", title, conditions: ", one thread", body: &md, plot: true })?;
    if !json {
        println!("{md}");
    }
    eprintln!("wrote {} and {}", page.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `report street`: the window's scene measured (see `crate::app::street_report`), the real
/// window run by `window` unless `--no-window` (the binary runs it under `xvfb-run`: the
/// library spawns no process), or with `--from-json` its page written again from
/// `OUT/street.json`.
#[cfg(feature = "render")]
pub fn report_street(data: DataSet, args: ReportStreetArgs, window: crate::app::WindowRunner<'_>) -> Result<ExitCode> {
    use crate::app::{StreetReport, StreetReportOptions, run_street_report, street_markdown};
    let ReportStreetArgs { db, out, fly_seconds, frames, no_window, from_json } = args;
    let window = if no_window { crate::app::WindowRunner::NotAsked } else { window };
    let report = if from_json {
        let json = out.join("street.json");
        let text = std::fs::read_to_string(&json).with_context(|| format!("reading {}", json.display()))?;
        serde_json::from_str::<StreetReport>(&text).with_context(|| format!("parsing {}", json.display()))?
    } else {
        let assets = super::window::open_assets(&db)?;
        let layout = super::world_commands::street_layout(data, None, 1)?;
        let opts = StreetReportOptions { fly_seconds, frames, db, ..StreetReportOptions::default() };
        let started = Instant::now();
        let report = run_street_report(&layout, &assets, &opts, window, |what| {
            eprintln!("[{:6.1} s] {what}", started.elapsed().as_secs_f64());
        })
        .map_err(super::error::CommandError::Message)?;
        write_atomic(&out.join("street.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
        report
    };
    let opts = StreetReportOptions { fly_seconds, frames, ..StreetReportOptions::default() };
    let md = street_markdown(&report, &opts);
    let title = "The endless street: frame rate and frame pacing";
    write_page(&out, &ReportPage { kind: "street", title, conditions: "", body: md.trim_end(), plot: false })?;
    println!("{md}");
    Ok(ExitCode::SUCCESS)
}

/// `report index`.
pub fn report_index(out: &Path) -> Result<ExitCode> {
    println!("wrote {}", write_report_index(out)?.display());
    Ok(ExitCode::SUCCESS)
}

/// One report kind's options as `crowdpatch report <kind> EXTRA…` gives them: its declared
/// defaults, so that `report` alone measures exactly what each kind does by default.
fn declared_defaults<T: clap::Args + clap::FromArgMatches>(extra: &[&str]) -> Result<T> {
    let command = T::augment_args(clap::Command::new("report"));
    let matches = command
        .try_get_matches_from(std::iter::once("report").chain(extra.iter().copied()))
        .map_err(|e| super::error::CommandError::Message(e.to_string()))?;
    T::from_arg_matches(&matches).map_err(|e| super::error::CommandError::Message(e.to_string()))
}

/// `report` alone: every measurement with its defaults, then `report/index.md`.
pub fn report_all(data: DataSet, #[cfg(feature = "render")] window: crate::app::WindowRunner<'_>) -> Result<ExitCode> {
    let out = PathBuf::from("report");
    let started = Instant::now();
    let step = |what: &str| eprintln!("== [{:6.0} s] {what}", started.elapsed().as_secs_f64());
    step("accuracy: avoidance phase step (trajectory sampling) × iteration cap");
    report_accuracy(&data, declared_defaults(&[])?)?;
    step("world: pattern variants and view distance");
    report_world(&data, declared_defaults(&[])?)?;
    step("city-scale: districts of 50 to 5,000 buildings, streamed and built");
    report_city_scale(&data, declared_defaults(&[])?)?;
    step("realism: the walkers against real pedestrians");
    report_realism(data.clone(), declared_defaults(&[])?)?;
    #[cfg(feature = "render")]
    {
        step("assets: Table 7.1");
        report_assets(declared_defaults(&["--out", "report"])?)?;
        step("render: LOD distances, representations, shadow quality, skinning");
        report_render(declared_defaults(&[])?)?;
        step("street: the book's scene and frame pacing");
        report_street(data, declared_defaults(&[])?, window)?;
    }
    report_index(&out)?;
    println!("({:.0} s)", started.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_alone_can_make_every_kinds_options_from_its_declared_defaults() {
        // A kind that gained a required flag would fail `report` only after the kinds before
        // it had measured for minutes: each must parse from its defaults alone.
        let accuracy: ReportAccuracyArgs = declared_defaults(&[]).unwrap();
        assert_eq!(
            (accuracy.template.as_str(), accuracy.patches, accuracy.out.as_path()),
            ("street", 40, Path::new("report"))
        );
        let _: ReportWorldArgs = declared_defaults(&[]).unwrap();
        let _: ReportCityScaleArgs = declared_defaults(&[]).unwrap();
        let realism: ReportRealismArgs = declared_defaults(&[]).unwrap();
        assert_eq!(realism.map, Path::new("maps/blocks.geojson"));
        let assets: ReportAssetsArgs = declared_defaults(&["--out", "report"]).unwrap();
        assert_eq!(assets.out.as_deref(), Some(Path::new("report")));
        #[cfg(feature = "render")]
        {
            let render: ReportRenderArgs = declared_defaults(&[]).unwrap();
            assert_eq!(render.counts, [200, 2000, 20000]);
            let street: ReportStreetArgs = declared_defaults(&[]).unwrap();
            assert!(!street.no_window && !street.from_json);
        }
        // A flag the kind does not have is an error, not ignored.
        assert!(declared_defaults::<ReportWorldArgs>(&["--json"]).is_err());
    }
}
