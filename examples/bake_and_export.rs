//! Bake a small patch library offline, then write it out twice: as the project's JSON export
//! (every patch's trajectories sampled) and as a CSV trajectory file in the layout of the
//! ETH/UCY pedestrian recordings (`frame,id,x,y,vx,vy`).
//!
//! ```text
//! cargo run --release --no-default-features --example bake_and_export -- [OUT_DIR]
//! ```

use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::Arc;

use crowdpatch::export::ExportStream;
use crowdpatch::library::{BakeOptions, LibraryStore, bake};
use crowdpatch::template::DataSet;
use crowdpatch::world::{RecordingFormat, RecordingOptions, gallery, write_recording};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).map_or_else(|| std::env::temp_dir().join("crowdpatch-example"), PathBuf::from);
    std::fs::create_dir_all(&dir)?;
    let data = DataSet::embedded()?;

    // Eight patches of the street template, seed 1, period 10 s. Baking the same options into
    // an existing file resumes it (here: finds it complete).
    let library = dir.join("street.db");
    let summary = bake(&data, &BakeOptions::new("street", 8, 1, 10.0), &library, &|done| eprintln!("{done} ids done"))?;
    println!("{}: {} patches, {:.2} ms per patch (median)", library.display(), summary.count, summary.ms_median);

    // Read them back; `get_fit` checks each patch (checksum, library settings, verify()).
    let store = LibraryStore::open_read_only(&library)?;
    let (period, limits) = (store.meta().period, store.meta().config.limits);
    let mut patches = Vec::new();
    for id in store.ids()? {
        patches.push((id, Arc::new(store.get_fit(id)?)));
    }

    // The JSON export, streamed one patch at a time.
    let json = dir.join("street.json");
    let mut doc = ExportStream::begin(BufWriter::new(std::fs::File::create(&json)?), period, &limits)?;
    for (id, patch) in &patches {
        doc.patch(*id, patch, [0.0, 0.0], 0.05)?;
    }
    doc.finish(&[])?;
    println!("{}: the export schema", json.display());

    // One period of every patch, side by side, a frame every 0.4 s (the recordings' 2.5 Hz).
    let csv = dir.join("street.csv");
    let opts = RecordingOptions { frame_dt: 0.4, duration: period, start: 0.0 };
    let (_, recorded) =
        write_recording(&gallery(patches), &opts, RecordingFormat::Csv, BufWriter::new(std::fs::File::create(&csv)?))?;
    println!("{}: {} walkers over {} frames", csv.display(), recorded.walkers, recorded.frames);
    Ok(())
}
