//! Build a top-down city from building footprints in GeoJSON: the free space is cut into
//! convex cells (spade), every cell gets a patch, neighbours share their edge patterns.
//!
//! ```text
//! cargo run --release --no-default-features --example city_from_geojson -- [maps/blocks.geojson]
//! ```

use std::path::PathBuf;

use crowdpatch::template::DataSet;
use crowdpatch::world::city::{MapOptions, partition, read_map};
use crowdpatch::world::{CityOptions, build_city, check_links};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let map = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/blocks.geojson"), PathBuf::from);
    let data = DataSet::embedded()?;
    let city_map = read_map(&map, None, &MapOptions::default())?;
    let cells = partition(&city_map)?;
    let city = build_city(&cells, &data, &CityOptions::default())?;
    let s = &city.stats;
    println!(
        "{}: {} cells, {} patches, {} trajectories, {:.0} walkers at once, {} doors",
        map.display(),
        s.cells,
        s.patches,
        s.trajectories,
        s.walkers,
        s.doors
    );
    // Every link joins an output to an input at the same place, time and velocity.
    let links = check_links(&city.patches);
    println!("links: {links:?}");
    Ok(())
}
