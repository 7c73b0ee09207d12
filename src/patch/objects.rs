//! Step 2 of patch creation: static and endogenous objects drawn from the template's
//! catalogue and placed without overlap, away from the crossings. Once placed they never
//! change; walkers avoid them.
//!
//! Fixed obstacles (the building block) come first and must lie inside the patch; then
//! statics and endogenous objects are placed by seeded rejection sampling, apart from each
//! other, from the walls and from every held crossing by a walker diameter + 15 cm. An object
//! that finds no free spot is left out (a patch may hold fewer objects). Endogenous loops are
//! closed sample loops over one period (π / laps), closed by construction.

use glam::{Mat2, Vec2};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

use super::error::GenerateError;
use super::patch::{EndogenousObject, Face, Outline, StaticObject};
use crate::geom::ConvexPolygon;
use crate::limits::{CROSSING_HORIZON, WalkerLimits};
use crate::template::{Catalogue, EndogenousBehaviour, EndogenousDef, Footprint, PatchTemplate};

/// Samples per period of a moving endogenous object.
const LOOP_SAMPLES: usize = 200;
const SWAY_SAMPLES: usize = 40;
/// Fastest an endogenous object may move, m/s (a trotting dog).
pub const ENDOGENOUS_MAX_SPEED: f32 = 3.0;

/// Segments a walker occupies right after (before) crossing: keep objects off them.
fn crossing_lanes(faces: &[Face]) -> Vec<(Vec2, Vec2)> {
    faces
        .iter()
        .flat_map(|f| {
            f.pattern.points.iter().map(move |p| {
                let at = f.position(p);
                (at, at + f.inward_normal() * (p.speed * CROSSING_HORIZON as f32))
            })
        })
        .collect()
}

struct Placer<'a> {
    polygon: &'a ConvexPolygon,
    lanes: Vec<(Vec2, Vec2)>,
    taken: Vec<Outline>,
    gap: f32,
}

impl Placer<'_> {
    fn fits(&self, shape: &Outline, reach: f32, centre: Vec2, skip: Option<usize>) -> bool {
        if self.polygon.inside_distance(centre) < reach + self.gap {
            return false;
        }
        let lane_clear =
            self.lanes.iter().all(|(a, b)| shape.segment_distance(a.as_dvec2(), b.as_dvec2()) as f32 >= self.gap);
        lane_clear && self.taken.iter().enumerate().all(|(i, t)| Some(i) == skip || t.distance(shape) >= self.gap)
    }

    fn random_point(&self, rng: &mut ChaCha8Rng) -> Vec2 {
        let (lo, hi) = self.polygon.bounds();
        Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y))
    }
}

fn placed_footprint(f: &Footprint, at: Vec2, angle: f32) -> Outline {
    match f {
        Footprint::Circle { radius } => Outline::Circle { centre: at, radius: *radius },
        Footprint::Polygon(v) => {
            let r = Mat2::from_angle(angle);
            Outline::Polygon(v.iter().map(|p| at + r * *p).collect())
        }
    }
}

fn sway_loop(centre: Vec2, sway: f32, phase0: f32) -> Vec<Vec2> {
    if sway <= 0.0 {
        return vec![centre];
    }
    (0..SWAY_SAMPLES)
        .map(|j| {
            let a = phase0 + std::f32::consts::TAU * j as f32 / SWAY_SAMPLES as f32;
            centre + Vec2::new(a.cos(), (2.0 * a).sin() * 0.5) * sway
        })
        .collect()
}
/// Places the template's objects. Counts are drawn from the template's ranges; an object
/// that finds no free spot after many tries is left out (a patch may hold fewer objects),
/// except fixed obstacles, which must lie inside the patch.
pub(crate) fn place_objects(
    template: &PatchTemplate,
    catalogue: &Catalogue,
    polygon: &ConvexPolygon,
    faces: &[Face],
    limits: &WalkerLimits,
    rng: &mut ChaCha8Rng,
) -> Result<(Vec<StaticObject>, Vec<EndogenousObject>), GenerateError> {
    let r = limits.radius;
    let mut placer = Placer { polygon, lanes: crossing_lanes(faces), taken: Vec::new(), gap: 2.0 * r + 0.15 };
    let mut statics = Vec::new();
    for (kind, points) in &template.fixed {
        if let Some(p) = points.iter().find(|p| polygon.inside_distance(**p) < -1e-3) {
            return Err(GenerateError::ObjectDoesNotFit {
                object: kind.clone(),
                why: format!("fixed vertex ({}, {}) lies outside the patch", p.x, p.y),
            });
        }
        let shape = Outline::Polygon(points.clone());
        placer.taken.push(shape.clone());
        statics.push(StaticObject { kind: kind.clone(), shape });
    }
    let benches = place_statics(template, catalogue, &mut placer, &mut statics, rng)?;
    let endogenous = place_endogenous(template, catalogue, faces, &mut placer, &benches, rng)?;
    Ok((statics, endogenous))
}

/// A template names an object the catalogue does not hold.
fn unknown(template: &PatchTemplate, what: &'static str, name: &str) -> GenerateError {
    GenerateError::Unknown { what, name: name.to_owned(), template: template.name.clone() }
}

/// The template's static objects, each at a random free spot (left out after 60 tries).
/// Returns the benches placed: (index in `placer.taken`, centre, angle), for seated people.
fn place_statics(
    template: &PatchTemplate,
    catalogue: &Catalogue,
    placer: &mut Placer<'_>,
    statics: &mut Vec<StaticObject>,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<(usize, Vec2, f32)>, GenerateError> {
    let mut benches: Vec<(usize, Vec2, f32)> = Vec::new();
    for pick in &template.statics {
        let def = catalogue.static_def(&pick.object).ok_or_else(|| unknown(template, "static object", &pick.object))?;
        let count = rng.random_range(pick.count.0..=pick.count.1.max(pick.count.0));
        for _ in 0..count {
            for _try in 0..60 {
                let at = placer.random_point(rng);
                let angle = rng.random_range(0.0..std::f32::consts::TAU);
                let shape = placed_footprint(&def.footprint, at, angle);
                if placer.fits(&shape, def.footprint.bounding_radius(), at, None) {
                    if def.name == "bench" {
                        benches.push((placer.taken.len(), at, angle));
                    }
                    placer.taken.push(shape.clone());
                    statics.push(StaticObject { kind: def.name.clone(), shape });
                    break;
                }
            }
        }
    }
    Ok(benches)
}

/// The template's endogenous objects, each by its behaviour; seated people take the free
/// `benches`.
fn place_endogenous(
    template: &PatchTemplate,
    catalogue: &Catalogue,
    faces: &[Face],
    placer: &mut Placer<'_>,
    benches: &[(usize, Vec2, f32)],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<EndogenousObject>, GenerateError> {
    let mut endogenous = Vec::new();
    let mut free_benches = benches.to_vec();
    for pick in &template.endogenous {
        let def = catalogue
            .endogenous_def(&pick.object)
            .ok_or_else(|| unknown(template, "endogenous object", &pick.object))?;
        let count = rng.random_range(pick.count.0..=pick.count.1.max(pick.count.0));
        for _ in 0..count {
            match &def.behaviour {
                EndogenousBehaviour::Seated { radius } => {
                    endogenous.extend(placer.seated(def, radius, &mut free_benches));
                }
                EndogenousBehaviour::Idle { radius, sway } => endogenous.extend(placer.idle(def, radius, sway, rng)),
                EndogenousBehaviour::Talking { radius, members, circle } => {
                    endogenous.extend(placer.talking(def, radius, members, circle, rng));
                }
                EndogenousBehaviour::Loop { radius, size, laps } => {
                    endogenous.extend(placer.looping(def, radius, size, laps, faces, rng));
                }
            }
        }
    }
    Ok(endogenous)
}

/// Where each kind of endogenous object goes (every one of them left out when it finds no
/// free spot).
impl Placer<'_> {
    /// A person seated on the front edge of the last free bench.
    fn seated(
        &mut self,
        def: &EndogenousDef,
        radius: &f32,
        free_benches: &mut Vec<(usize, Vec2, f32)>,
    ) -> Option<EndogenousObject> {
        let (slot, centre, angle) = free_benches.pop()?;
        let at = centre + Mat2::from_angle(angle) * Vec2::new(0.0, 0.3);
        let shape = Outline::Circle { centre: at, radius: *radius };
        if self.fits(&shape, *radius, at, Some(slot)) {
            self.taken.push(shape);
            return Some(EndogenousObject { kind: def.name.clone(), radius: *radius, laps: 1, samples: vec![at] });
        }
        None
    }

    /// A person standing and swaying at a random free spot.
    fn idle(
        &mut self,
        def: &EndogenousDef,
        radius: &f32,
        sway: &f32,
        rng: &mut ChaCha8Rng,
    ) -> Option<EndogenousObject> {
        for _try in 0..60 {
            let at = self.random_point(rng);
            let shape = Outline::Circle { centre: at, radius: radius + sway };
            if self.fits(&shape, radius + sway, at, None) {
                self.taken.push(shape);
                let phase0 = rng.random_range(0.0..std::f32::consts::TAU);
                return Some(EndogenousObject {
                    kind: def.name.clone(),
                    radius: *radius,
                    laps: 1,
                    samples: sway_loop(at, *sway, phase0),
                });
            }
        }
        None
    }

    /// A group of people on a circle at a random free spot, facing in (empty when none fits).
    fn talking(
        &mut self,
        def: &EndogenousDef,
        radius: &f32,
        members: &(u32, u32),
        circle: &f32,
        rng: &mut ChaCha8Rng,
    ) -> Vec<EndogenousObject> {
        let n = rng.random_range(members.0.max(1)..=members.1.max(members.0.max(1)));
        let reach = circle + radius + 0.03;
        let mut group = Vec::new();
        for _try in 0..60 {
            let at = self.random_point(rng);
            let shape = Outline::Circle { centre: at, radius: reach };
            if self.fits(&shape, reach, at, None) {
                self.taken.push(shape);
                let a0 = rng.random_range(0.0..std::f32::consts::TAU);
                for m in 0..n {
                    let a = a0 + std::f32::consts::TAU * m as f32 / n as f32;
                    let seat = at + Vec2::new(a.cos(), a.sin()) * *circle;
                    group.push(EndogenousObject {
                        kind: def.name.clone(),
                        radius: *radius,
                        laps: 1,
                        samples: sway_loop(seat, 0.03, a),
                    });
                }
                break;
            }
        }
        group
    }

    /// A walker of an elliptic circuit, its size and laps drawn so that it moves slower than
    /// [`ENDOGENOUS_MAX_SPEED`].
    fn looping(
        &mut self,
        def: &EndogenousDef,
        radius: &f32,
        size: &(f32, f32),
        laps: &(u32, u32),
        faces: &[Face],
        rng: &mut ChaCha8Rng,
    ) -> Option<EndogenousObject> {
        let period = faces.first().map_or(10.0, |f| f.pattern.period) as f32;
        for _try in 0..60 {
            let a = rng.random_range(size.0..=size.1);
            let b = rng.random_range(size.0..=a);
            let laps = rng.random_range(laps.0.max(1)..=laps.1.max(laps.0.max(1)));
            // Ramanujan's perimeter of the ellipse; slow down by fewer laps if needed.
            let perimeter = std::f32::consts::PI * (3.0 * (a + b) - ((3.0 * a + b) * (a + 3.0 * b)).sqrt());
            if perimeter * laps as f32 / period > ENDOGENOUS_MAX_SPEED * 0.9 {
                continue;
            }
            let at = self.random_point(rng);
            let reach = a + radius;
            let shape = Outline::Circle { centre: at, radius: reach };
            if self.fits(&shape, reach, at, None) {
                self.taken.push(shape);
                let rot = Mat2::from_angle(rng.random_range(0.0..std::f32::consts::PI));
                let samples = (0..LOOP_SAMPLES)
                    .map(|j| {
                        let phi = std::f32::consts::TAU * (laps as usize * j) as f32 / LOOP_SAMPLES as f32;
                        at + rot * Vec2::new(a * phi.cos(), b * phi.sin())
                    })
                    .collect();
                return Some(EndogenousObject { kind: def.name.clone(), radius: *radius, laps, samples });
            }
        }
        None
    }
}
