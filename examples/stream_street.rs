//! Stream the endless street around a moving camera and read every walker's position each
//! frame: what a game engine does with crowdpatch (its renderer would draw `views`).
//!
//! ```text
//! cargo run --release --no-default-features --example stream_street
//! ```

use std::sync::Arc;

use crowdpatch::patch::GenerationConfig;
use crowdpatch::template::DataSet;
use crowdpatch::world::{PatchLibrary, StreetConfig, StreetLayout, StreetRecipe, StreetWorld};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = Arc::new(DataSet::embedded()?);
    let recipe = StreetRecipe::endless_street(&data)?;
    let layout = Arc::new(StreetLayout::new(recipe, data, 1, GenerationConfig::default())?);
    // Patches are generated on worker threads as the camera moves and kept in the library.
    let library = Arc::new(PatchLibrary::new());
    let mut world = StreetWorld::new(layout, library, StreetConfig::default(), 0.0)?;
    let mut views = Vec::new();
    for frame in 0..600u32 {
        let t = f64::from(frame) / 60.0;
        // The camera walks east at 1.5 m/s: patches stream in ahead and out behind.
        world.update(1.5 * t, 1.5, t)?;
        if frame == 0 {
            // Wait for the first view's patches once; later frames never wait.
            world.settle()?;
        }
        world.evaluate(&mut views);
        if frame % 120 == 0 {
            let first = views.first().map(|v| (v.id, v.world(), v.velocity));
            println!("t = {t:4.1} s: {} walkers; first {first:?}", views.len());
        }
    }
    let audit = world.population().audit();
    println!("after 10 s: {:?}; lost {}, duplicated {}", world.population().stats(), audit.lost, audit.duplicated);
    Ok(())
}
