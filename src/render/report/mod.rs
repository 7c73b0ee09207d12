//! `crowdpatch report render`: what rendering accuracy costs in time, measured on this
//! machine's GPU. For 200, 2,000 and 20,000 humans: all deformable (the reference), all rigid,
//! all impostor, and the LOD mix over a sweep of LOD distances — GPU time per frame (timestamp
//! queries), CPU time per stage, PSNR and silhouette IoU against the all-deformable render of
//! the same frame; then shadow-map size × PCF samples against shadow error and time; and the
//! book's Table 7.1 column "max displayable at 30 Hz" per representation, from the measured
//! cost per human.
//!
//! Files: `statistic` (median or mean of timed frames), `rows` (what is measured and the report's
//! rows), `measure` (the measurements), `markdown` (the report as markdown and plots).

mod markdown;
mod measure;
mod rows;
mod statistic;

pub use markdown::{render_markdown, render_panels};
pub use measure::run_render_report;
pub use rows::{Displayable, RenderReport, RenderReportOptions, RenderRow, ShadowRow, SkinningRow, attach_storage};
pub use statistic::{MEDIAN_MIN_FRAMES, Statistic};
