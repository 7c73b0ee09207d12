//! Worlds assembled from patches (book 7.7.4–7.7.5): the endless street grown bottom-up
//! around a camera ([`StreetWorld`]), the top-down city ([`city`]), the links between
//! neighbouring patches and the runtime [`Population`] that hands walkers across them.
//!
//! Pure: no graphics. Patches come from the library by key; the world adds only where they
//! stand (an f64 origin) and who their neighbours are.

mod cache;
pub mod city;
mod city_first_view;
mod city_journal;
mod city_patches;
mod city_pipeline;
mod city_store;
mod city_stream;
mod error;
mod export;
mod gltf;
mod layout;
mod library;
mod links;
mod population;
mod recipe;
mod recording;
mod run;
mod street;
mod svg;
mod view;

pub use cache::{CACHE_APPLICATION_ID, CacheOpen, PatchCache, cache_identity, default_cache_path};
pub use city_first_view::StreamedCity;
pub use city_journal::{CityJournal, JOURNAL_APPLICATION_ID};
pub use city_patches::{
    City, CityGenerator, CityOptions, CityStats, CityTimings, build_city, build_city_journaled,
    build_city_with_progress,
};
pub use city_pipeline::{CityBuild, CityFileError, build_city_from_map, first_view, walker_spots};
pub use city_store::{CITY_APPLICATION_ID, CITY_SCHEMA_VERSION, CityStoreError, open_city, save_city};
pub use city_stream::{
    CityStream, FIRST_VIEW_RADIUS, STREAM_CHUNK, STREAM_RADIUS, cell_centres, cells_near, generate_around,
};
pub use error::WorldError;
pub use export::{CameraPath, MAX_STRETCH, check_stretch, export_placed, street_stretch, write_placed};
pub use gltf::{GltfError, GltfScene, GltfSummary, MAX_KEYFRAMES, gltf_scene, write_glb_points};
pub use layout::{CellId, CellPlan, StreetLayout};
pub use library::{PatchLibrary, SEEDS_PER_KEY, generate_key};
pub use links::{Link, LinkCheck, check_links, cross_border_clearance, links};
pub use population::{
    Audit, MotionLanes, Placed, Played, Population, PopulationStats, Walker, WalkerMotion, WalkerView,
};
pub use recipe::{Axis, BEHAVIOURS, BehaviourRecipe, ColumnKind, ENDLESS_STREET, EdgeRule, RowRecipe, StreetRecipe};
pub use recording::{
    CSV_HEADER, DURATION_RANGE, FRAME_DT_RANGE, GALLERY_GAP, MAX_FRAMES, RecordingError, RecordingFormat,
    RecordingOptions, RecordingSummary, gallery, play_frames, write_recording,
};
pub use run::{HeadlessOptions, HeadlessReport, run_headless, run_headless_with_progress};
pub use street::{StreetConfig, StreetStats, StreetWorld};
pub use svg::world_svg;
pub use view::{SimulationView, ViewCone};
