//! # crowdpatch
//!
//! Crowd patches (Yersin, Maïm, Pettré, Thalmann 2009; Thalmann & Musse, *Crowd Simulation*,
//! ch. 7.7): small convex pieces of ground, each holding a perfectly periodic local crowd,
//! joined to their neighbours through shared space-time boundary conditions (patterns).
//!
//! Data flows one way: data files ([`template::DataSet`]) → [`pattern`]s and templates →
//! [`patch`]es → [`library`] → world → crowd → render. The core is pure: it knows nothing of
//! graphics.

// Every public item says what it is (CI denies warnings, so an undocumented one fails it).
#![warn(missing_docs)]

#[cfg(feature = "render")]
pub mod app;
pub mod cli;
pub mod crowd;
pub mod export;
pub mod geom;
pub mod glb;
pub mod library;
pub mod limits;
pub mod output;
pub mod patch;
pub mod pattern;
#[cfg(feature = "render")]
pub mod render;
pub mod report;
pub mod ron_file;
pub mod seed;
pub mod sqlite_file;
pub mod stats;
pub mod template;
pub mod text;
pub mod time;
pub mod world;
