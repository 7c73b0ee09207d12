//! What the street benchmarks share: the shipped street and a library filled beforehand.

use std::sync::Arc;

use crowdpatch::patch::GenerationConfig;
use crowdpatch::template::DataSet;
use crowdpatch::world::{PatchLibrary, StreetConfig, StreetLayout, StreetRecipe, StreetWorld};

/// The shipped endless street, seed 1.
pub fn layout() -> Arc<StreetLayout> {
    let data = Arc::new(DataSet::embedded().expect("embedded data"));
    let recipe = StreetRecipe::endless_street(&data).expect("shipped recipe");
    Arc::new(StreetLayout::new(recipe, data, 1, GenerationConfig::default()).expect("layout"))
}

/// A library holding every key of a long stretch (the street's key set is finite), so that
/// a measured loop generates nothing.
pub fn warm_library(layout: &Arc<StreetLayout>) -> Arc<PatchLibrary> {
    let library = Arc::new(PatchLibrary::new());
    let config = StreetConfig { view_ahead: 400.0, threads: 0, ..StreetConfig::default() };
    let mut w = StreetWorld::new(Arc::clone(layout), Arc::clone(&library), config, 0.0).expect("world");
    for k in 0..100 {
        w.update(f64::from(k) * 200.0, 30.0, f64::from(k)).expect("update");
    }
    w.settle().expect("settle");
    library
}
