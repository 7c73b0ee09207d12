//! The `crowdpatch-export` JSON schema, version 1 (documented in the README).
//!
//! Samples are the runtime's own interpolation ([`Trajectory::sample`]) evaluated at every
//! multiple of `sample_dt` inside a trajectory's span, plus both ends. Trajectory knots lie
//! on the phase grid (multiples of its step h), so when `sample_dt` divides h every knot is a
//! sample and straight lines between samples are the motion exactly.

use serde::Serialize;

use crate::limits::WalkerLimits;
use crate::patch::{Patch, Shape, Trajectory};

#[derive(Serialize)]
pub struct ExportDocument {
    pub format: &'static str,
    pub version: u32,
    pub period: f64,
    pub walker_radius: f32,
    pub limits: ExportLimits,
    pub patches: Vec<ExportPatch>,
    pub links: Vec<ExportLink>,
}

/// A link of a world: trajectory `from = [patch, exo]` ends where `to = [patch, exo]` starts
/// (patch = index in `patches`, which is also its `id` in a world export).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ExportLink {
    pub from: [usize; 2],
    pub to: [usize; 2],
}

#[derive(Serialize)]
pub struct ExportLimits {
    pub v_min: f32,
    pub v_max: f32,
}

#[derive(Serialize)]
pub struct ExportPatch {
    pub id: u64,
    pub template: String,
    pub origin: [f64; 2],
    pub polygon: Vec<[f32; 2]>,
    pub faces: Vec<ExportFace>,
    #[serde(rename = "static")]
    pub statics: Vec<ExportStatic>,
    pub endogenous: Vec<ExportEndogenous>,
    pub exogenous: Vec<ExportExogenous>,
}

#[derive(Serialize)]
pub struct ExportFace {
    pub pattern: String,
    pub points: Vec<ExportPoint>,
}

#[derive(Serialize)]
pub struct ExportPoint {
    pub p: [f32; 2],
    pub t: f64,
    pub dir: &'static str,
    pub speed: f32,
}

#[derive(Serialize)]
pub struct ExportCircle {
    pub c: [f32; 2],
    pub r: f32,
}

#[derive(Serialize)]
pub struct ExportStatic {
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub circle: Option<ExportCircle>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f32; 2]>>,
}

#[derive(Serialize)]
pub struct ExportEndogenous {
    pub kind: String,
    pub radius: f32,
    pub samples: Vec<[f64; 3]>,
}

#[derive(Serialize)]
pub struct ExportExogenous {
    pub id: usize,
    pub input: [u16; 2],
    pub output: [u16; 2],
    pub samples: Vec<[f64; 3]>,
}

fn xy(p: glam::Vec2) -> [f32; 2] {
    [p.x, p.y]
}

/// Sample times of a span: `start`, every multiple of `dt` strictly inside, `end`.
fn sample_times(start: f64, end: f64, dt: f64) -> Vec<f64> {
    let mut times = vec![start];
    let mut j = (start / dt).floor() as i64 + 1;
    loop {
        let t = j as f64 * dt;
        if t >= end - 1e-9 {
            break;
        }
        if t > start + 1e-9 {
            times.push(t);
        }
        j += 1;
    }
    times.push(end);
    times
}

fn exogenous(i: usize, tr: &Trajectory, patch: &Patch, dt: f64) -> ExportExogenous {
    // Every knot is a sample too, so straight lines between samples are the motion exactly
    // whatever `dt` (with a `dt` that divides the grid step the knots are samples already).
    let mut times = sample_times(tr.t_start, tr.t_end, dt);
    times.extend(tr.times(&patch.grid));
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let samples = times
        .into_iter()
        .map(|t| {
            let (p, _) = tr.sample(t, &patch.grid);
            [t, f64::from(p.x), f64::from(p.y)]
        })
        .collect();
    ExportExogenous {
        id: i,
        input: [tr.input.face, tr.input.point],
        output: [tr.output.face, tr.output.point],
        samples,
    }
}

fn one_patch(id: u64, patch: &Patch, origin: [f64; 2], dt: f64) -> ExportPatch {
    let period = patch.period();
    ExportPatch {
        id,
        template: patch.template.clone(),
        origin,
        polygon: patch.polygon.vertices().iter().map(|v| xy(*v)).collect(),
        faces: patch
            .faces
            .iter()
            .map(|f| ExportFace {
                pattern: f.pattern.name.clone(),
                points: f
                    .pattern
                    .points
                    .iter()
                    .map(|p| ExportPoint {
                        p: xy(f.position(p)),
                        t: p.t,
                        dir: if f.is_input(p) { "in" } else { "out" },
                        speed: p.speed,
                    })
                    .collect(),
            })
            .collect(),
        statics: patch
            .statics
            .iter()
            .map(|s| match &s.shape {
                Shape::Circle { centre, radius } => ExportStatic {
                    kind: s.kind.clone(),
                    circle: Some(ExportCircle { c: xy(*centre), r: *radius }),
                    polygon: None,
                },
                Shape::Polygon(v) => ExportStatic {
                    kind: s.kind.clone(),
                    circle: None,
                    polygon: Some(v.iter().map(|p| xy(*p)).collect()),
                },
            })
            .collect(),
        endogenous: patch
            .endogenous
            .iter()
            .map(|o| ExportEndogenous {
                kind: o.kind.clone(),
                radius: o.radius,
                samples: sample_times(0.0, period, dt)
                    .into_iter()
                    .map(|t| {
                        // Phase π is phase 0: the closing sample equals the first.
                        let p = o.position(if t >= period { 0.0 } else { t }, period);
                        [t, f64::from(p.x), f64::from(p.y)]
                    })
                    .collect(),
            })
            .collect(),
        exogenous: patch.trajectories.iter().enumerate().map(|(i, tr)| exogenous(i, tr, patch, dt)).collect(),
    }
}

/// Builds the export document for `patches` (id, patch) of a library of `period` and
/// `limits`, sampled every `sample_dt` seconds (origins zero, no links).
/// Precondition: `sample_dt` is at least a millisecond (the CLI checks it) and the patches
/// passed `verify()`.
#[must_use]
pub fn export_document(period: f64, limits: &WalkerLimits, patches: &[(u64, Patch)], sample_dt: f64) -> ExportDocument {
    let placed: Vec<(u64, &Patch, [f64; 2])> = patches.iter().map(|(id, p)| (*id, p, [0.0, 0.0])).collect();
    export_world(period, limits, &placed, Vec::new(), sample_dt)
}

/// Builds the export document of a world: patches (id, patch, world origin) and the links
/// between them. Same preconditions as [`export_document`].
#[must_use]
pub fn export_world(
    period: f64,
    limits: &WalkerLimits,
    patches: &[(u64, &Patch, [f64; 2])],
    links: Vec<ExportLink>,
    sample_dt: f64,
) -> ExportDocument {
    ExportDocument {
        format: "crowdpatch-export",
        version: 1,
        period,
        walker_radius: limits.radius,
        limits: ExportLimits { v_min: limits.v_min, v_max: limits.v_max },
        patches: patches.iter().map(|(id, p, o)| one_patch(*id, p, *o, sample_dt)).collect(),
        links,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_times_cover_span_on_multiples() {
        let t = sample_times(0.33, 1.0, 0.25);
        assert_eq!(t, vec![0.33, 0.5, 0.75, 1.0]);
        let t = sample_times(0.5, 1.0, 0.25);
        assert_eq!(t, vec![0.5, 0.75, 1.0]);
    }
}
