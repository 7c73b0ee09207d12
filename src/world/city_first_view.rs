//! A streamed city up to its first view: the map read and cut into cells within the
//! streamed limits, the camera placed over its busiest street, and the cells around the spot
//! it looks at generated. The city window and `report city-scale` share it, so what the
//! report measures is what the window opens.

use std::path::Path;
use std::sync::Arc;

use glam::{DVec2, DVec3};

use super::city::{CityMap, MapOptions, Partition, RegionLimits, partition_within, read_map};
use super::city_patches::{CityGenerator, CityOptions};
use super::city_pipeline::first_view;
use super::city_stream::{FIRST_VIEW_RADIUS, cell_centres, cells_near, generate_around};
use super::error::WorldError;
use super::population::Placed;
use crate::template::DataSet;

/// A city streamed around the camera, before its first frame.
pub struct StreamedCity {
    /// The cleaned map, in local metres.
    pub map: CityMap,
    /// Generates each cell's patch on demand (none generated yet when made).
    pub generator: CityGenerator,
    /// Each cell's centre, by cell index.
    pub centres: Vec<DVec2>,
    /// The first view's eye (x east, y up, z south, metres), yaw and pitch (radians), as
    /// [`first_view`] places it over the cell centres.
    pub eye: DVec3,
    /// Radians about +y, 0 looks east.
    pub yaw: f64,
    /// Radians, negative looks down.
    pub pitch: f64,
    /// The spot on the ground the first view looks at.
    pub look: DVec2,
}

impl StreamedCity {
    /// Reads the map at `map_path` (with its optional `boundary`) within the streamed limits
    /// ([`RegionLimits::STREAMED`], whatever `map_opts.limits` says) and cuts its free space
    /// into cells.
    ///
    /// # Errors
    /// The map's or partition's [`super::city::CityError`], or a template `opts` names that
    /// `data` lacks.
    pub fn open(
        map_path: &Path,
        boundary: Option<&Path>,
        map_opts: &MapOptions,
        data: Arc<DataSet>,
        opts: CityOptions,
    ) -> Result<Self, WorldError> {
        let map_opts = MapOptions { limits: RegionLimits::STREAMED, ..map_opts.clone() };
        let map = read_map(map_path, boundary, &map_opts)?;
        let cells = partition_within(&map, &RegionLimits::STREAMED)?;
        Self::from_cells(map, cells, data, opts)
    }

    /// The streamed city of `map` cut into `cells`, its first view placed.
    ///
    /// # Errors
    /// A partition the generator refuses, or a template `opts` names that `data` lacks.
    pub fn from_cells(
        map: CityMap,
        cells: Partition,
        data: Arc<DataSet>,
        opts: CityOptions,
    ) -> Result<Self, WorldError> {
        let generator = CityGenerator::new(Arc::new(cells), data, opts)?;
        let centres = cell_centres(&generator);
        // Cells are small where streets are narrow: each centre counts 1.
        let spots: Vec<(DVec2, usize)> = centres.iter().map(|c| (*c, 1)).collect();
        let (eye, yaw, pitch) = first_view(&map, &spots);
        let look = DVec2::new(eye.x, -eye.z) + DVec2::from_angle(yaw) * (eye.y / (-pitch).tan().max(1e-3));
        Ok(Self { map, generator, centres, eye, yaw, pitch, look })
    }

    /// Generates the cells within [`FIRST_VIEW_RADIUS`] of the spot the first view looks at
    /// and returns their placed patches, nearest first.
    ///
    /// # Errors
    /// A cell whose patch cannot be generated.
    pub fn generate_first_view(&mut self) -> Result<Vec<Placed>, WorldError> {
        generate_around(&mut self.generator, &self.centres, self.look, FIRST_VIEW_RADIUS, |_, _, _| true)?;
        let first = cells_near(&self.centres, self.look, FIRST_VIEW_RADIUS);
        Ok(first.iter().filter_map(|&i| self.generator.placed(i)).collect())
    }
}
