//! The streamed city: the worker generates the cells near the spot asked for and nothing
//! else, sends a cell the window let go again when it is needed again, and the generator's
//! patches are the same whatever the thread count.

use std::sync::Arc;

use glam::DVec2;

use crowdpatch::template::DataSet;
use crowdpatch::world::city::{MapOptions, Partition, RegionLimits, partition_within, read_map};
use crowdpatch::world::{CityGenerator, CityOptions, CityStream, generate_around};

fn district() -> Partition {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/district.geojson");
    let opts = MapOptions { limits: RegionLimits::STREAMED, ..MapOptions::default() };
    partition_within(&read_map(&path, None, &opts).unwrap(), &RegionLimits::STREAMED).unwrap()
}

fn generator(cells: &Partition) -> CityGenerator {
    let data = DataSet::embedded().unwrap();
    CityGenerator::new(Arc::new(cells.clone()), Arc::new(data), CityOptions::default()).unwrap()
}

/// The centre of cell `i`, recomputed here from the partition.
fn centre(cells: &Partition, i: usize) -> DVec2 {
    let v = &cells.cells[i].vertices;
    v.iter().fold(DVec2::ZERO, |s, p| s + *p) / v.len() as f64
}

#[test]
fn a_streamed_city_generates_the_cells_near_the_spot_and_no_other() {
    let cells = district();
    let at = DVec2::new(10.0, -20.0);
    // More cells than one chunk: `finish` waits for the whole request, not its first chunk.
    let radius = 90.0;
    let mut stream = CityStream::spawn(generator(&cells), radius, []);
    stream.request(at);
    let placed = stream.finish().unwrap();
    let mut got: Vec<usize> = placed.iter().map(|p| p.id as usize).collect();
    got.sort_unstable();
    got.dedup();
    // Counted by brute force over the partition: every cell whose centre is within reach.
    let want: Vec<usize> = (0..cells.cells.len()).filter(|&i| centre(&cells, i).distance(at) <= radius).collect();
    assert!(
        want.len() > crowdpatch::world::STREAM_CHUNK && want.len() * 3 < cells.cells.len(),
        "{} of {}",
        want.len(),
        cells.cells.len()
    );
    assert_eq!(got, want, "the cells sent are exactly those within {radius} m");
    for p in &placed {
        let ring = &cells.cells[p.id as usize].vertices;
        let local0 = p.origin + p.patch.polygon.vertices()[0].as_dvec2();
        assert!(ring.iter().any(|v| v.distance(local0) < 1e-3), "cell {} placed where its polygon is", p.id);
    }
}

#[test]
fn a_cell_let_go_is_sent_again_when_needed_and_not_made_twice() {
    let cells = district();
    let at = DVec2::new(-30.0, 15.0);
    let mut stream = CityStream::spawn(generator(&cells), 40.0, []);
    stream.request(at);
    // Wait for the first answer: everything within 40 m.
    let mut first = Vec::new();
    while first.is_empty() {
        first = stream.take_ready().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let mut seen = first.clone();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let expected = (0..cells.cells.len()).filter(|&i| centre(&cells, i).distance(at) <= 40.0).count();
    while seen.len() < expected && std::time::Instant::now() < deadline {
        seen.extend(stream.take_ready().unwrap());
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert_eq!(seen.len(), expected);
    let gone = seen[0].clone();
    // The same spot again sends nothing; after a release it sends that cell alone, the same patch.
    stream.request(at);
    stream.release(gone.id);
    stream.request(at);
    let again = stream.finish().unwrap();
    assert_eq!(again.len(), 1, "{:?}", again.iter().map(|p| p.id).collect::<Vec<_>>());
    assert_eq!(again[0].id, gone.id);
    assert!(Arc::ptr_eq(&again[0].patch, &gone.patch), "sent again, not made again");
}

#[test]
fn the_generator_makes_the_same_patches_on_one_thread_and_on_two() {
    let cells = district();
    let centres: Vec<DVec2> = (0..cells.cells.len()).map(|i| centre(&cells, i)).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut g = generator(&cells);
            for at in [DVec2::new(0.0, 0.0), DVec2::new(60.0, 10.0)] {
                generate_around(&mut g, &centres, at, 50.0, |_, _, _| true).unwrap();
            }
            (0..cells.cells.len())
                .filter_map(|i| g.placed(i))
                .map(|p| (p.id, p.patch.trajectories.iter().map(|t| t.points.clone()).collect::<Vec<_>>()))
                .collect::<Vec<_>>()
        })
    };
    let one = run(1);
    assert!(one.len() > 50, "{} cells", one.len());
    assert_eq!(one, run(2));
}
