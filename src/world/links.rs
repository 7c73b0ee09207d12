//! Links between neighbouring patches: each trajectory that ends at an output points to the
//! trajectory that starts at the matching input of the neighbour (same edge pattern, same
//! point index), and the continuity of every link measured in world coordinates.
//!
//! Trajectory `k` of patch A ends at output (face f, point i); the neighbour B across f holds
//! the same pattern on its face f′, where point i is an input; the link points to B's
//! trajectory starting there. Same point, same absolute time (lap arithmetic on the shared
//! `t`), and both sides are held on the edge normal at the pattern's speed: C¹.

use std::collections::HashMap;

use super::population::Placed;
use crate::time::circular_difference;

/// `from = (patch, trajectory)` ends where `to = (patch, trajectory)` starts; indices into
/// the slice of placed patches the links were computed for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Link {
    /// (patch index, trajectory index) of the trajectory ending at an output.
    pub from: (usize, u32),
    /// (patch index, trajectory index) of the neighbour's trajectory starting at that point.
    pub to: (usize, u32),
}

/// Every link among `placed`, in (patch, trajectory) order.
#[must_use]
pub fn links(placed: &[Placed]) -> Vec<Link> {
    links_and_gaps(placed).0
}

/// Links, and the crossings of shared edges (between two patches of `placed`) that have no
/// partner on the other side.
fn links_and_gaps(placed: &[Placed]) -> (Vec<Link>, usize) {
    let index: HashMap<u64, usize> = placed.iter().enumerate().map(|(i, p)| (p.id, i)).collect();
    // (patch, face, point) -> trajectory starting there.
    let mut starts: HashMap<(usize, u16, u16), u32> = HashMap::new();
    for (i, p) in placed.iter().enumerate() {
        for (k, tr) in p.patch.trajectories.iter().enumerate() {
            starts.insert((i, tr.input.face, tr.input.point), k as u32);
        }
    }
    let mut out = Vec::new();
    let mut gaps = 0;
    let mut linked_inputs = std::collections::HashSet::new();
    for (i, p) in placed.iter().enumerate() {
        for (k, tr) in p.patch.trajectories.iter().enumerate() {
            let Some(&Some((nid, nface))) = p.neighbours.get(usize::from(tr.output.face)) else { continue };
            let Some(&j) = index.get(&nid) else { continue };
            match starts.get(&(j, nface, tr.output.point)) {
                Some(&m) => {
                    out.push(Link { from: (i, k as u32), to: (j, m) });
                    linked_inputs.insert((j, nface, tr.output.point));
                }
                None => gaps += 1,
            }
        }
    }
    // Inputs on shared edges that no output reaches.
    for (i, p) in placed.iter().enumerate() {
        for tr in &p.patch.trajectories {
            let Some(&Some((nid, _))) = p.neighbours.get(usize::from(tr.input.face)) else { continue };
            if index.contains_key(&nid) && !linked_inputs.contains(&(i, tr.input.face, tr.input.point)) {
                gaps += 1;
            }
        }
    }
    out.sort();
    (out, gaps)
}

/// Continuity of the links among a set of placed patches.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LinkCheck {
    /// Links measured.
    pub links: usize,
    /// Crossings of shared edges without a partner (must be 0).
    pub unlinked: usize,
    /// Largest world-position jump at a link, metres.
    pub position: f64,
    /// Largest time mismatch at a link (mod π), seconds.
    pub time: f64,
    /// Largest velocity jump at a link, m/s.
    pub velocity: f64,
}

/// Measures every link among `placed`: position (world f64), time (mod the period) and
/// velocity (last segment of one side against the first of the other).
#[must_use]
pub fn check_links(placed: &[Placed]) -> LinkCheck {
    let (all, unlinked) = links_and_gaps(placed);
    let mut c = LinkCheck { links: all.len(), unlinked, ..LinkCheck::default() };
    for l in &all {
        let (a, b) = (&placed[l.from.0], &placed[l.to.0]);
        let (ta, tb) = (&a.patch.trajectories[l.from.1 as usize], &b.patch.trajectories[l.to.1 as usize]);
        let (pa, va) = ta.sample(ta.t_end, &a.patch.grid);
        let (pb, vb) = tb.sample(tb.t_start, &b.patch.grid);
        let position = (a.origin + pa.as_dvec2()).distance(b.origin + pb.as_dvec2());
        let time = circular_difference(ta.t_end, tb.t_start, a.patch.period()).abs();
        c.position = c.position.max(position);
        c.time = c.time.max(time);
        c.velocity = c.velocity.max(f64::from(va.distance(vb)));
    }
    c
}

/// The closest two walkers of *different* patches among `placed` ever come (exact closest
/// approach between knots, every period shift), skipping the one instant where a walker is
/// handed over (the same person on both sides of a link). Patches are compared when their
/// bounding boxes come within `reach` metres, so corner neighbours count too.
/// Returns (distance, patch a, patch b, time) of the closest pair, `None` if no pair overlaps
/// in time.
#[must_use]
pub fn cross_border_clearance(placed: &[Placed], reach: f64) -> Option<(f64, usize, usize, f64)> {
    use crate::geom::{Motion, closest_approach};
    let bounds: Vec<(glam::DVec2, glam::DVec2)> = placed
        .iter()
        .map(|p| {
            let (lo, hi) = p.patch.polygon.bounds();
            (p.origin + lo.as_dvec2(), p.origin + hi.as_dvec2())
        })
        .collect();
    let mut best: Option<(f64, usize, usize, f64)> = None;
    for i in 0..placed.len() {
        for j in i + 1..placed.len() {
            let (a_lo, a_hi) = bounds[i];
            let (b_lo, b_hi) = bounds[j];
            if a_lo.x > b_hi.x + reach || b_lo.x > a_hi.x + reach || a_lo.y > b_hi.y + reach || b_lo.y > a_hi.y + reach
            {
                continue;
            }
            let (pa, pb) = (&placed[i], &placed[j]);
            let period = pa.patch.period();
            // `b`'s points in `a`'s frame (the offset is small: neighbours).
            let offset = (pb.origin - pa.origin).as_vec2();
            let face_to_b = pa.neighbours.iter().position(|n| n.is_some_and(|(id, _)| id == pb.id));
            for ta in &pa.patch.trajectories {
                let times_a = ta.times(&pa.patch.grid);
                for tb in &pb.patch.trajectories {
                    let times_b = tb.times(&pb.patch.grid);
                    let points_b: Vec<glam::Vec2> = tb.points.iter().map(|p| *p + offset).collect();
                    let k_lo = ((ta.t_start - tb.t_end) / period).ceil() as i64;
                    let k_hi = ((ta.t_end - tb.t_start) / period).floor() as i64;
                    for k in k_lo..=k_hi {
                        let shift = k as f64 * period;
                        let handed = |from_end: f64, to_start: f64| (from_end - to_start).abs() < 1e-6;
                        let a_to_b = face_to_b == Some(usize::from(ta.output.face))
                            && pa.neighbours[usize::from(ta.output.face)].map(|(_, f)| f) == Some(tb.input.face)
                            && ta.output.point == tb.input.point
                            && handed(ta.t_end, tb.t_start + shift);
                        let b_to_a = face_to_b == Some(usize::from(ta.input.face))
                            && pa.neighbours[usize::from(ta.input.face)].map(|(_, f)| f) == Some(tb.output.face)
                            && ta.input.point == tb.output.point
                            && handed(tb.t_end + shift, ta.t_start);
                        if a_to_b || b_to_a {
                            continue;
                        }
                        let ma = Motion { times: &times_a, points: &ta.points, shift: 0.0 };
                        let mb = Motion { times: &times_b, points: &points_b, shift };
                        if let Some((d, t)) = closest_approach(ma, mb)
                            && best.is_none_or(|b| d < b.0)
                        {
                            best = Some((d, i, j, t));
                        }
                    }
                }
            }
        }
    }
    best
}
