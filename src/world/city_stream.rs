//! The top-down city streamed around the camera, as the street is: a worker thread owns the
//! [`CityGenerator`] and, asked for a spot, generates the cells within a radius of it, nearest
//! first, in chunks (the cells of one chunk in parallel on rayon's pool), sending each chunk's
//! patches back as soon as it is done and looking for a newer spot between chunks. Cells
//! nobody comes near are never generated (book 7.7: levels of simulation). The window keeps
//! what is near the camera loaded and tells the worker what it let go, so that a cell it
//! needs again is sent again (its patch stays in the generator: it is not made twice).

use std::collections::BTreeSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;

use glam::DVec2;

use super::city_patches::CityGenerator;
use super::error::WorldError;
use super::population::Placed;

/// Cells within this distance (m) of the spot the camera looks at are generated.
pub const STREAM_RADIUS: f64 = 200.0;
/// The cells generated before the window opens: within this distance (m) of the first view's
/// spot (the rest follow on the worker).
pub const FIRST_VIEW_RADIUS: f64 = 110.0;
/// Cells generated between two looks for a newer spot.
pub const STREAM_CHUNK: usize = 192;
/// A spot this close (m) to the last one asked for is not asked for again.
const MIN_MOVE: f64 = 8.0;

/// What the window asks of the worker.
struct Request {
    at: DVec2,
    /// Cells the window let go since the last request.
    released: Vec<u64>,
}

/// The cells within `radius` of `at`, nearest first (ties by index).
#[must_use]
pub fn cells_near(centres: &[DVec2], at: DVec2, radius: f64) -> Vec<usize> {
    let mut near: Vec<(f64, usize)> =
        centres.iter().enumerate().map(|(i, c)| (c.distance(at), i)).filter(|(d, _)| *d <= radius).collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    near.into_iter().map(|(_, i)| i).collect()
}

/// One streaming step, as the worker runs it: the cells within `radius` of `at`, nearest
/// first, generated [`STREAM_CHUNK`] at a time; after each chunk `after(generator, chunk,
/// changed)` is told which cells it held and which patches are new or made again, and
/// returns whether to go on. Returns the cells asked for.
///
/// # Errors
/// As [`CityGenerator::generate`].
pub fn generate_around(
    generator: &mut CityGenerator,
    centres: &[DVec2],
    at: DVec2,
    radius: f64,
    mut after: impl FnMut(&CityGenerator, &[usize], &[usize]) -> bool,
) -> Result<usize, WorldError> {
    let near = cells_near(centres, at, radius);
    for chunk in near.chunks(STREAM_CHUNK) {
        let changed = generator.generate(chunk.iter().copied())?;
        if !after(generator, chunk, &changed) {
            break;
        }
    }
    Ok(near.len())
}

/// Each cell's centre (the mean of its vertices), world metres.
#[must_use]
pub fn cell_centres(generator: &CityGenerator) -> Vec<DVec2> {
    generator
        .partition()
        .cells
        .iter()
        .map(|c| c.vertices.iter().copied().sum::<DVec2>() / c.vertices.len().max(1) as f64)
        .collect()
}

/// The streaming worker and its channels.
pub struct CityStream {
    requests: Option<Sender<Request>>,
    /// Set on drop: the worker stops after its current chunk.
    stop: Arc<AtomicBool>,
    results: Receiver<Result<Vec<Placed>, WorldError>>,
    worker: Option<JoinHandle<()>>,
    last: Option<DVec2>,
    released: Vec<u64>,
    /// Cells within this distance (m) of the spot asked for are generated.
    pub radius: f64,
}

impl CityStream {
    /// Starts the worker on `generator`. `delivered` are the cells the window already holds
    /// (generated before, e.g. for the first view).
    #[must_use]
    pub fn spawn(mut generator: CityGenerator, radius: f64, delivered: impl IntoIterator<Item = usize>) -> Self {
        let (requests, inbox) = mpsc::channel::<Request>();
        let (outbox, results) = mpsc::channel();
        let mut delivered: BTreeSet<usize> = delivered.into_iter().collect();
        let stop = Arc::new(AtomicBool::new(false));
        let stopping = Arc::clone(&stop);
        let worker = std::thread::Builder::new()
            .name("city stream".into())
            .spawn(move || {
                let centres = cell_centres(&generator);
                let mut pending: Option<Request> = None;
                loop {
                    let Some(mut req) = pending.take().or_else(|| inbox.recv().ok()) else { return };
                    // Only the newest spot counts; every release counts.
                    while let Ok(newer) = inbox.try_recv() {
                        req.released.extend(newer.released);
                        req.at = newer.at;
                    }
                    for id in &req.released {
                        delivered.remove(&(*id as usize));
                    }
                    let mut gone = false;
                    let stepped =
                        generate_around(&mut generator, &centres, req.at, radius, |generator, chunk, changed| {
                            let mut send: BTreeSet<usize> = changed.iter().copied().collect();
                            send.extend(chunk.iter().copied().filter(|i| !delivered.contains(i)));
                            let placed: Vec<Placed> = send.iter().filter_map(|&i| generator.placed(i)).collect();
                            delivered.extend(placed.iter().map(|p| p.id as usize));
                            if !placed.is_empty() && outbox.send(Ok(placed)).is_err() {
                                gone = true;
                                return false;
                            }
                            if stopping.load(Ordering::Relaxed) {
                                gone = true;
                                return false;
                            }
                            match inbox.try_recv() {
                                Ok(newer) => {
                                    pending = Some(newer);
                                    false
                                }
                                // No newer spot, or no more to come (`finish`): this request is answered to
                                // its end.
                                Err(TryRecvError::Empty | TryRecvError::Disconnected) => true,
                            }
                        });
                    if let Err(e) = stepped {
                        let _ = outbox.send(Err(e));
                        return;
                    }
                    if gone {
                        return;
                    }
                }
            })
            .ok();
        Self { requests: Some(requests), stop, results, worker, last: None, released: Vec::new(), radius }
    }

    /// Asks for the cells around `at` (nothing when it moved less than a few metres since the
    /// last ask and nothing was let go).
    pub fn request(&mut self, at: DVec2) {
        if self.released.is_empty() && self.last.is_some_and(|l| l.distance(at) < MIN_MOVE) {
            return;
        }
        self.last = Some(at);
        if let Some(tx) = &self.requests {
            let _ = tx.send(Request { at, released: std::mem::take(&mut self.released) });
        }
    }

    /// Tells the worker the window let cell `id` go: asked for again, it is sent again.
    pub fn release(&mut self, id: u64) {
        self.released.push(id);
    }

    /// The patches made or sent since the last call.
    ///
    /// # Errors
    /// The worker's generation failed (it stops then), or the worker is gone.
    pub fn take_ready(&mut self) -> Result<Vec<Placed>, WorldError> {
        let mut out = Vec::new();
        loop {
            match self.results.try_recv() {
                Ok(Ok(placed)) => out.extend(placed),
                Ok(Err(e)) => return Err(e),
                Err(TryRecvError::Empty) => return Ok(out),
                Err(TryRecvError::Disconnected) => {
                    return if self.worker.as_ref().is_some_and(|w| !w.is_finished()) || !out.is_empty() {
                        Ok(out)
                    } else {
                        Err(WorldError::Recipe("the city's streaming worker stopped".into()))
                    };
                }
            }
        }
    }

    /// Waits until the worker has answered every request so far (tests, headless runs):
    /// returns everything it sent.
    ///
    /// # Errors
    /// As [`CityStream::take_ready`].
    pub fn finish(mut self) -> Result<Vec<Placed>, WorldError> {
        self.requests = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
        let mut out = Vec::new();
        while let Ok(r) = self.results.try_recv() {
            out.extend(r?);
        }
        Ok(out)
    }
}

impl Drop for CityStream {
    fn drop(&mut self) {
        // The worker ends after its current chunk.
        self.stop.store(true, Ordering::Relaxed);
        self.requests = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}
