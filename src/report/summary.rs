//! The few lines each command prints about what it did: a bake, a library audit, a
//! patch, a headless street run, a city build, a window's frames. Text only; every number is
//! what the run measured, and what it did not measure is "—", never 0.

use std::fmt::{self, Display, Formatter};

use crate::library::{Audit, BakeSummary, PatchCheck};
use crate::patch::Patch;
use crate::stats::{measured, quantile_sorted};
use crate::world::{CityBuild, HeadlessReport, LinkCheck};

impl Display for BakeSummary {
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let s = self;
        writeln!(
            f,
            "baked {} `{}` patches this run ({} in the file, resumed from id {}) on {} threads in {:.2} s",
            s.generated_this_run, s.template, s.count, s.resumed_from, s.threads, s.total_seconds
        )?;
        // Times of this run's ids only: a run that resumed a finished file timed none ("—").
        let timed = s.generated_this_run + s.failed > 0;
        let ms = |x: f64| if timed { format!("{x:.2}") } else { "—".into() };
        writeln!(
            f,
            "generation time per patch: median {} ms, p99 {} ms, mean {} ms, max {} ms",
            ms(s.ms_median),
            ms(s.ms_p99),
            ms(s.ms_mean),
            ms(s.ms_max)
        )?;
        write!(
            f,
            "walkers present per patch: {} on average; rejected draws: {}; failed ids: {}; file: {} bytes",
            if s.count > 0 { format!("{:.1}", s.walkers_present_mean) } else { "—".into() },
            s.rejected_draws,
            s.failed,
            s.file_bytes
        )?;
        for (kind, n) in &s.rejections {
            write!(f, "\n  rejected {n} × {kind}")?;
        }
        Ok(())
    }
}

impl Display for Audit {
    /// The closing line of `crowdpatch verify` (after the file's name).
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} patches verified, {} with violations; closest walkers {} m apart",
            self.patches,
            self.unfit,
            measured(Some(self.closest_walkers), 3)
        )
    }
}

/// What `crowdpatch inspect --patch ID` prints of patch `id` and its fitness `check`.
#[must_use]
pub fn patch_description(id: u64, p: &Patch, check: &PatchCheck) -> String {
    let mut text = format!(
        "patch {id}: template `{}`, {} faces, {} static and {} endogenous objects, {} trajectories, {:.1} walkers present",
        p.template,
        p.faces.len(),
        p.statics.len(),
        p.endogenous.len(),
        p.trajectories.len(),
        p.mean_walkers_present()
    );
    for (i, face) in p.faces.iter().enumerate() {
        text += &format!(
            "\n  face {i}: pattern {} ({} crossings{})",
            face.pattern.id(),
            face.pattern.points.len(),
            if face.reversed { ", reversed" } else { "" }
        );
    }
    // A patch without walkers has no speeds to report ("—", not 0).
    let walkers = !p.trajectories.is_empty();
    let stat = |x: f64, digits: usize| if walkers { measured(Some(x), digits) } else { "—".into() };
    text += &format!(
        "\n  verify: {} problems; closest walkers {} m; speeds {}–{} m/s; max acceleration {} m/s²",
        check.problems.len(),
        stat(check.stats.min_walker_distance, 3),
        stat(check.stats.min_speed, 2),
        stat(check.stats.max_speed, 2),
        stat(check.stats.max_acceleration, 2)
    );
    for v in &check.problems {
        text += &format!("\n  patch {id}: {v}");
    }
    text
}

impl Display for HeadlessReport {
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let r = self;
        writeln!(
            f,
            "street: {:.0} s simulated at {} m/s, {} steps{}, {:.2} s wall",
            r.duration,
            r.camera_speed,
            r.steps,
            if r.real_time { " paced to real time" } else { " as fast as possible" },
            r.wall_seconds
        )?;
        writeln!(
            f,
            "  patches: {} loaded, {} generated, {} evicted; at most {} in view, {} in memory",
            r.patches_loaded, r.patches_generated, r.patches_evicted, r.patches_in_view_max, r.patches_in_memory_max
        )?;
        // No request: no hit rate; nothing generated: no generation time ("—", not 0).
        let requests = r.library_hits + r.library_misses;
        let generated = r.patches_generated > 0;
        let gen_ms = |x: f64| if generated { format!("{x:.2}") } else { "—".into() };
        writeln!(
            f,
            "  library: {} hits, {} misses (hit rate {} %), {} patches held; generation p50 {} ms, p99 {} ms",
            r.library_hits,
            r.library_misses,
            if requests > 0 { format!("{:.1}", 100.0 * r.hit_rate) } else { "—".into() },
            r.library_patches,
            gen_ms(r.generation_ms_p50),
            gen_ms(r.generation_ms_p99)
        )?;
        writeln!(
            f,
            "  walkers: {} alive (max {}), {} hand-offs, {} entered, {} left at the region's boundary",
            r.walkers_alive, r.walkers_alive_max, r.handoffs, r.walkers_entered, r.walkers_left
        )?;
        write!(
            f,
            "  lost {}, duplicated {}, broken links {}, steps with a patch in view not ready {} (all must be 0); warm-up {:.0} ms",
            r.walkers_lost, r.walkers_duplicated, r.broken_links, r.not_ready_steps, r.warm_up_ms
        )
    }
}

/// What `crowdpatch city --out` prints of a city `build` and its `links`.
#[must_use]
pub fn city_description(build: &CityBuild, links: &LinkCheck) -> String {
    let s = &build.city.stats;
    let (cells, t) = (&build.cells, &build.timings);
    let mut text = format!("city: {} buildings ({:?})", build.map.buildings.len(), build.map.stats);
    text += &format!(
        "\n  {} triangles → {} convex cells ({} thin), free area {:.1} m²",
        cells.stats.triangles, s.cells, s.thin_cells, cells.free_area
    );
    text += &format!(
        "\n  {} patches, {} trajectories, {:.1} walkers present on average; {} of {} shared edges carry walkers, {} doors; {} edges emptied in {} rounds",
        s.patches,
        s.trajectories,
        s.walkers,
        s.shared_edges_with_walkers,
        s.shared_edges,
        s.doors,
        s.edges_emptied,
        s.rounds
    );
    if !s.failures.is_empty() {
        text += &format!("\n  cell generations that emptied edges, by cause: {:?}", s.failures);
    }
    text += &format!(
        "\n  links: {} (unlinked {}), jumps ≤ {:.1e} m, {:.1e} s, {:.3} m/s",
        links.links, links.unlinked, links.position, links.time, links.velocity
    );
    text += &format!(
        "\n  time: read {:.1} ms, triangulate + merge {:.1} ms, patches {:.1} ms, write {:.1} ms",
        t.read_ms, t.partition_ms, t.patches_ms, t.write_ms
    );
    text
}

/// Median, 99th percentile and worst of a run's frame intervals, milliseconds (`None`
/// when no interval was measured).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameTimes {
    /// Median frame interval, ms.
    pub median: f64,
    /// 99th percentile of the frame intervals, ms.
    pub p99: f64,
    /// Longest frame interval, ms.
    pub worst: f64,
}

impl FrameTimes {
    /// The summary of `frame_ms`, or `None` for no frames.
    #[must_use]
    pub fn of(frame_ms: &[f64]) -> Option<Self> {
        let mut sorted = frame_ms.to_vec();
        sorted.sort_by(f64::total_cmp);
        (!sorted.is_empty()).then(|| Self {
            median: quantile_sorted(&sorted, 0.5),
            p99: quantile_sorted(&sorted, 0.99),
            worst: quantile_sorted(&sorted, 1.0),
        })
    }

    /// Frames per second at the median interval ("—" for none or 0 ms).
    #[must_use]
    pub fn fps(times: Option<Self>) -> String {
        times.map(|t| t.median).filter(|&m| m > 0.0).map_or_else(|| "—".to_string(), |m| format!("{:.1}", 1e3 / m))
    }

    /// `median ms (fps), p99 ms, worst ms` with "—" for what was not measured.
    #[must_use]
    pub fn describe(times: Option<Self>) -> String {
        let ms = |pick: fn(&Self) -> f64| times.as_ref().map_or_else(|| "—".to_string(), |t| format!("{:.1}", pick(t)));
        format!(
            "median {} ms ({} fps), p99 {} ms, worst {} ms",
            ms(|t| t.median),
            Self::fps(times),
            ms(|t| t.p99),
            ms(|t| t.worst)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_are_quantiles_of_the_intervals_and_none_without_frames() {
        assert_eq!(FrameTimes::of(&[]), None);
        assert_eq!(FrameTimes::describe(None), "median — ms (— fps), p99 — ms, worst — ms");
        let t = FrameTimes::of(&[40.0, 10.0, 20.0]).unwrap();
        assert_eq!((t.median, t.worst), (20.0, 40.0));
        assert_eq!(FrameTimes::fps(Some(t)), "50.0");
        assert!(t.p99 > 39.0 && t.p99 <= 40.0, "{t:?}");
    }
}
