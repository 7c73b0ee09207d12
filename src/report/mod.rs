//! Measured trade-offs: what accuracy costs in time. Every number comes from running the
//! code at the moment the report is made; nothing is pasted.

mod accuracy;
mod assets;
mod city_scale;
mod files;
mod plot;
mod realism;
mod summary;
mod table;
mod world;

pub use accuracy::{
    ACCEL_WINDOW, AccuracyOptions, AccuracyRow, CROWD_TEMPLATES, CrowdStats, Reference, accuracy_markdown,
    crowd_markdown, crowd_statistics, max_acceleration_over, run_accuracy,
};
pub use assets::{AssetsReport, LodSize, RepresentationStorage, assets_markdown, assets_report};
pub use city_scale::{
    CityScaleOptions, CityScaleRow, GridReuse, city_scale_markdown, grid_geojson, run_city_scale, run_grid_reuse,
};
pub use files::{ReportPage, anchor, ensure_dir, write_page, write_report_index};
pub use plot::{Panel, PlotError, Series, plot_accuracy, plot_panels};
pub use realism::{
    RealismOptions, RealismRow, Spread, city_row, library_row, realism_markdown, realism_panels, street_row,
};
pub use summary::{FrameTimes, city_description, patch_description};
pub use world::{VariantRow, ViewRow, WorldReportOptions, run_world_report, world_markdown, world_panels};

pub use crate::stats::quantile;
pub use table::markdown_table;
