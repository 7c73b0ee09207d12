//! Ground patches and static objects: unit meshes (box, sphere, cylinder) instanced with a
//! model matrix, a colour and a material (the ground's procedural texture), and free-form
//! meshes in the render frame (a map's ground polygons and extruded footprints), merged by
//! colour and material so that a city costs a handful of draws.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use glam::{DVec2, Mat4, Quat, Vec2, Vec3};

use crate::geom::{TriangulateError, triangulate_polygon};
use serde::{Deserialize, Serialize};

/// Ground materials (procedural in `static.wgsl`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Material {
    /// The instance's colour alone; with ground detail off every material is drawn so.
    #[default]
    Plain = 0,
    /// Offset rows of rounded stones, 0.22 × 0.18 m, with dark joints.
    Cobblestone = 1,
    /// Fine-grained noise.
    Asphalt = 2,
    /// Blades at two scales of noise.
    Grass = 3,
    /// Square slabs, 0.6 m, with joints.
    Paving = 4,
}

/// A unit mesh the static pipeline instances.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitMesh {
    /// [−½, ½]³.
    Box,
    /// Radius ½ at the origin.
    Sphere,
    /// Radius ½, y ∈ [0, 1].
    Cylinder,
}

pub const UNIT_MESHES: [UnitMesh; 3] = [UnitMesh::Box, UnitMesh::Sphere, UnitMesh::Cylinder];

/// One instance: a model matrix, an RGB colour and a material.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct StaticInstance {
    /// Unit mesh → render frame, column-major.
    pub model: [f32; 16],
    /// Linear RGB, and in `w` the [`Material`] as a float.
    pub colour: [f32; 4],
}

impl StaticInstance {
    /// An instance of a unit mesh placed by `model`, coloured `colour` (linear RGB).
    #[must_use]
    pub fn new(model: Mat4, colour: [f32; 3], material: Material) -> Self {
        Self { model: model.to_cols_array(), colour: [colour[0], colour[1], colour[2], material as u32 as f32] }
    }
}

/// Triangles in the render frame with one colour and material: vertices are position and
/// normal (the unit meshes' layout), triangles counter-clockwise seen from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolyMesh {
    /// Position (render frame) and normal of each vertex.
    pub vertices: Vec<[f32; 6]>,
    /// Three vertex indices per triangle.
    pub indices: Vec<u32>,
    /// Linear RGB.
    pub colour: [f32; 3],
    /// The ground's procedural texture (plain for buildings).
    pub material: Material,
}

impl PolyMesh {
    fn triangle(&mut self, p: [Vec3; 3], n: Vec3) {
        let base = self.vertices.len() as u32;
        for v in p {
            self.vertices.push([v.x, v.y, v.z, n.x, n.y, n.z]);
        }
        self.indices.extend([base, base + 1, base + 2]);
    }

    /// Total area of the triangles whose normal points up (roofs and grounds), m².
    #[must_use]
    pub fn area_facing_up(&self) -> f64 {
        self.triangles()
            .filter(|(_, n)| n.y > 0.5)
            .map(|(t, _)| f64::from(0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()))
            .sum()
    }

    /// The triangles and their stored normals.
    pub fn triangles(&self) -> impl Iterator<Item = ([Vec3; 3], Vec3)> + '_ {
        self.indices.chunks_exact(3).map(|t| {
            let v = |i: u32| {
                let a = self.vertices[i as usize];
                Vec3::new(a[0], a[1], a[2])
            };
            let a = self.vertices[t[0] as usize];
            ([v(t[0]), v(t[1]), v(t[2])], Vec3::new(a[3], a[4], a[5]))
        })
    }
}

/// The static scene: instances per shape, and the free-form meshes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Statics {
    /// Instances of the unit box: grounds, blocks, benches.
    pub boxes: Vec<StaticInstance>,
    /// Instances of the unit sphere (lamp heads, tree crowns).
    pub spheres: Vec<StaticInstance>,
    /// Instances of the unit cylinder (lamp poles, tree trunks).
    pub cylinders: Vec<StaticInstance>,
    /// Free-form meshes, one per colour and material. Shared (`Arc`) so that the renderer
    /// uploads them again only when they are replaced, not every frame; the builders below
    /// copy them first when shared.
    pub meshes: Arc<Vec<PolyMesh>>,
}

impl Statics {
    /// The instances of one unit mesh.
    #[must_use]
    pub fn of(&self, shape: UnitMesh) -> &[StaticInstance] {
        match shape {
            UnitMesh::Box => &self.boxes,
            UnitMesh::Sphere => &self.spheres,
            UnitMesh::Cylinder => &self.cylinders,
        }
    }

    /// Whether there is no instance of any shape and no mesh (nothing static to draw).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty() && self.spheres.is_empty() && self.cylinders.is_empty() && self.meshes.is_empty()
    }

    /// The mesh of `colour` and `material`, made when there is none yet.
    fn mesh(&mut self, colour: [f32; 3], material: Material) -> &mut PolyMesh {
        let meshes = Arc::make_mut(&mut self.meshes);
        let i = match meshes.iter().position(|m| m.colour == colour && m.material == material) {
            Some(i) => i,
            None => {
                meshes.push(PolyMesh { colour, material, ..PolyMesh::default() });
                meshes.len() - 1
            }
        };
        &mut meshes[i]
    }

    /// A flat ground polygon at height `y`: `outer` minus `holes`, in the render frame's
    /// ground plane (x, z), either orientation.
    ///
    /// # Errors
    /// When the polygon cannot be triangulated (too few vertices, not finite).
    pub fn ground_polygon(
        &mut self,
        outer: &[Vec2],
        holes: &[Vec<Vec2>],
        y: f32,
        colour: [f32; 3],
        material: Material,
    ) -> Result<(), TriangulateError> {
        let tris = plan_triangles(outer, holes)?;
        let mesh = self.mesh(colour, material);
        for t in tris {
            mesh.triangle(t.map(|p| Vec3::new(p.x, y, p.y)), Vec3::Y);
        }
        Ok(())
    }

    /// A footprint extruded to `height` m: a flat roof over `outer` minus `holes` (the
    /// courtyards) and a wall on every ring edge facing away from the solid, so a courtyard's
    /// walls face into it. Rings in the render frame's ground plane (x, z), either orientation.
    ///
    /// # Errors
    /// When the footprint cannot be triangulated (too few vertices, not finite).
    pub fn extruded(
        &mut self,
        outer: &[Vec2],
        holes: &[Vec<Vec2>],
        height: f32,
        colour: [f32; 3],
    ) -> Result<(), TriangulateError> {
        // The roof: the footprint as a plain ground polygon at the building's height.
        self.ground_polygon(outer, holes, height, colour, Material::Plain)?;
        let mesh = self.mesh(colour, Material::Plain);
        for (k, ring) in std::iter::once(outer).chain(holes.iter().map(Vec::as_slice)).enumerate() {
            // The solid lies left of an outer ring walked counter-clockwise in (x, z) seen from
            // above (+y), right of a hole's: walk each ring so that the solid is on its left.
            let from_above_ccw = plan_area(ring) < 0.0;
            let reverse = from_above_ccw == (k > 0);
            let n = ring.len();
            for i in 0..n {
                let (mut a, mut b) = (ring[i], ring[(i + 1) % n]);
                if reverse {
                    std::mem::swap(&mut a, &mut b);
                }
                let d = b - a;
                if d.length_squared() < 1e-12 {
                    continue;
                }
                // Solid on the left seen from above: the outward normal is the right of d.
                let normal = Vec3::new(-d.y, 0.0, d.x).normalize();
                let (a0, b0) = (Vec3::new(a.x, 0.0, a.y), Vec3::new(b.x, 0.0, b.y));
                let up = Vec3::Y * height;
                mesh.triangle([a0, b0, a0 + up], normal);
                mesh.triangle([b0, b0 + up, a0 + up], normal);
            }
        }
        Ok(())
    }

    /// A ground rectangle (x, z ranges) 2 cm thick, its top at y = 0.
    pub fn ground(&mut self, min: [f32; 2], max: [f32; 2], colour: [f32; 3], material: Material) {
        let size = Vec3::new((max[0] - min[0]).abs(), 0.02, (max[1] - min[1]).abs());
        let centre = Vec3::new(0.5 * (min[0] + max[0]), -0.01, 0.5 * (min[1] + max[1]));
        self.boxes.push(StaticInstance::new(
            Mat4::from_scale_rotation_translation(size, Quat::IDENTITY, centre),
            colour,
            material,
        ));
    }

    /// An axis-aligned block standing on the ground.
    pub fn block(&mut self, min: [f32; 2], max: [f32; 2], height: f32, colour: [f32; 3]) {
        let size = Vec3::new((max[0] - min[0]).abs(), height, (max[1] - min[1]).abs());
        let centre = Vec3::new(0.5 * (min[0] + max[0]), 0.5 * height, 0.5 * (min[1] + max[1]));
        self.boxes.push(StaticInstance::new(
            Mat4::from_scale_rotation_translation(size, Quat::IDENTITY, centre),
            colour,
            Material::Plain,
        ));
    }

    /// A bench: seat and back, 1.6 m long, facing `heading`.
    pub fn bench(&mut self, at: Vec3, heading: f32) {
        let r = Quat::from_rotation_y(heading);
        let wood = [0.45, 0.3, 0.18];
        let part = |size: Vec3, offset: Vec3| Mat4::from_scale_rotation_translation(size, r, at + r * offset);
        self.boxes.push(StaticInstance::new(
            part(Vec3::new(1.6, 0.06, 0.45), Vec3::new(0.0, 0.45, 0.0)),
            wood,
            Material::Plain,
        ));
        self.boxes.push(StaticInstance::new(
            part(Vec3::new(1.6, 0.4, 0.06), Vec3::new(0.0, 0.7, -0.22)),
            wood,
            Material::Plain,
        ));
        for x in [-0.7, 0.7] {
            self.boxes.push(StaticInstance::new(
                part(Vec3::new(0.06, 0.45, 0.4), Vec3::new(x, 0.225, 0.0)),
                [0.2; 3],
                Material::Plain,
            ));
        }
    }

    /// A street lamp, 4.5 m.
    pub fn lamp(&mut self, at: Vec3) {
        let pole = Mat4::from_scale_rotation_translation(Vec3::new(0.12, 4.5, 0.12), Quat::IDENTITY, at);
        self.cylinders.push(StaticInstance::new(pole, [0.15; 3], Material::Plain));
        let head = Mat4::from_scale_rotation_translation(Vec3::splat(0.4), Quat::IDENTITY, at + Vec3::Y * 4.6);
        self.spheres.push(StaticInstance::new(head, [0.95, 0.92, 0.8], Material::Plain));
    }

    /// A tree: trunk and crown, `height` metres.
    pub fn tree(&mut self, at: Vec3, height: f32) {
        let h = height.max(1.0);
        let trunk = Mat4::from_scale_rotation_translation(Vec3::new(0.25, 0.55 * h, 0.25), Quat::IDENTITY, at);
        self.cylinders.push(StaticInstance::new(trunk, [0.35, 0.25, 0.15], Material::Plain));
        let crown =
            Mat4::from_scale_rotation_translation(Vec3::splat(0.6 * h), Quat::IDENTITY, at + Vec3::Y * 0.68 * h);
        self.spheres.push(StaticInstance::new(crown, [0.2, 0.45, 0.18], Material::Plain));
    }
}

/// Twice the signed area of a ring in (x, z) by the shoelace formula: positive when the ring
/// runs counter-clockwise in the (x, z) plane, which seen from above (+y) is clockwise.
fn plan_area(ring: &[Vec2]) -> f32 {
    (0..ring.len()).map(|i| ring[i].perp_dot(ring[(i + 1) % ring.len()])).sum()
}

/// Whether every turn of `ring` goes the same way (strictly) and every vertex is finite.
fn strictly_convex(ring: &[Vec2]) -> bool {
    let n = ring.len();
    let turns = (0..n).map(|i| (ring[(i + 1) % n] - ring[i]).perp_dot(ring[(i + 2) % n] - ring[(i + 1) % n]));
    let (mut pos, mut neg) = (0, 0);
    for t in turns {
        if !t.is_finite() {
            return false;
        }
        pos += usize::from(t > 0.0);
        neg += usize::from(t < 0.0);
    }
    (pos == n) != (neg == n)
}

/// The triangles of `outer` minus `holes` in (x, z), wound counter-clockwise seen from above
/// (so that their normal is +y).
fn plan_triangles(outer: &[Vec2], holes: &[Vec<Vec2>]) -> Result<Vec<[Vec2; 3]>, TriangulateError> {
    if holes.is_empty() && outer.len() >= 3 && strictly_convex(outer) {
        // A convex ring (every cell of a city): a fan, no triangulator.
        let flip = plan_area(outer) > 0.0;
        return Ok((1..outer.len() - 1)
            .map(|i| if flip { [outer[0], outer[i + 1], outer[i]] } else { [outer[0], outer[i], outer[i + 1]] })
            .collect());
    }
    let to64 = |r: &[Vec2]| r.iter().map(|p| p.as_dvec2()).collect::<Vec<DVec2>>();
    let holes: Vec<Vec<DVec2>> = holes.iter().map(|h| to64(h)).collect();
    let tris = triangulate_polygon(&to64(outer), &holes)?;
    // Counter-clockwise in (x, z) is clockwise seen from +y: swap two corners.
    Ok(tris.into_iter().map(|t| [t[0].as_vec2(), t[2].as_vec2(), t[1].as_vec2()]).collect())
}

/// Positions and normals of a unit mesh, and its triangle indices (counter-clockwise outside).
#[must_use]
pub fn unit_mesh(shape: UnitMesh) -> (Vec<[f32; 6]>, Vec<u32>) {
    let (mut v, mut idx) = (Vec::new(), Vec::new());
    match shape {
        UnitMesh::Box => {
            for axis in 0..3 {
                for sign in [-1.0f32, 1.0] {
                    let mut n = [0.0f32; 3];
                    n[axis] = sign;
                    let n = Vec3::from(n);
                    let (u, w) = n.any_orthonormal_pair();
                    let base = v.len() as u32;
                    for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                        let p = 0.5 * (n + a * u + b * w);
                        v.push([p.x, p.y, p.z, n.x, n.y, n.z]);
                    }
                    // Wind counter-clockwise seen from outside.
                    if u.cross(w).dot(n) > 0.0 {
                        idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
                    } else {
                        idx.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
                    }
                }
            }
        }
        UnitMesh::Sphere => {
            let (rings, segs) = (8u32, 12u32);
            for r in 0..=rings {
                let phi = std::f32::consts::PI * r as f32 / rings as f32;
                for s in 0..=segs {
                    let th = std::f32::consts::TAU * s as f32 / segs as f32;
                    let n = Vec3::new(phi.sin() * th.cos(), phi.cos(), phi.sin() * th.sin());
                    let p = 0.5 * n;
                    v.push([p.x, p.y, p.z, n.x, n.y, n.z]);
                }
            }
            for r in 0..rings {
                for s in 0..segs {
                    let a = r * (segs + 1) + s;
                    let b = a + segs + 1;
                    idx.extend([a, a + 1, b, a + 1, b + 1, b]);
                }
            }
        }
        UnitMesh::Cylinder => {
            let segs = 12u32;
            for s in 0..=segs {
                let th = std::f32::consts::TAU * s as f32 / segs as f32;
                let n = Vec3::new(th.cos(), 0.0, th.sin());
                for y in [0.0f32, 1.0] {
                    v.push([0.5 * n.x, y, 0.5 * n.z, n.x, 0.0, n.z]);
                }
            }
            for s in 0..segs {
                let a = 2 * s;
                idx.extend([a, a + 1, a + 2, a + 1, a + 3, a + 2]);
            }
            let top = v.len() as u32;
            v.push([0.0, 1.0, 0.0, 0.0, 1.0, 0.0]);
            for s in 0..=segs {
                let th = std::f32::consts::TAU * s as f32 / segs as f32;
                v.push([0.5 * th.cos(), 1.0, 0.5 * th.sin(), 0.0, 1.0, 0.0]);
            }
            for s in 0..segs {
                idx.extend([top, top + 2 + s, top + 1 + s]);
            }
        }
    }
    (v, idx)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f32, z0: f32, x1: f32, z1: f32) -> Vec<Vec2> {
        vec![Vec2::new(x0, z0), Vec2::new(x1, z0), Vec2::new(x1, z1), Vec2::new(x0, z1)]
    }

    /// Even–odd point in ring, (x, z): the oracle for "outside the solid".
    fn inside(ring: &[Vec2], p: Vec2) -> bool {
        let mut c = false;
        for i in 0..ring.len() {
            let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
            if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
                c = !c;
            }
        }
        c
    }

    /// An extruded footprint with a courtyard, both rings in either orientation: the roof's
    /// area is the shoelace area of the ring less the courtyard's, every triangle winds so
    /// that its geometric normal is the stored one, and every wall's normal points out of the
    /// solid (a step along it from the wall's middle leaves the footprint or enters the yard).
    #[test]
    fn an_extruded_footprint_has_its_courtyard_and_walls_facing_out() {
        for (flip_outer, flip_yard) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut outer = rect(0.0, 0.0, 30.0, 20.0);
            let mut yard = rect(10.0, 5.0, 20.0, 15.0);
            if flip_outer {
                outer.reverse();
            }
            if flip_yard {
                yard.reverse();
            }
            let mut s = Statics::default();
            s.extruded(&outer, std::slice::from_ref(&yard), 12.0, [0.7, 0.5, 0.4]).unwrap();
            let mesh = &s.meshes[0];
            assert!((mesh.area_facing_up() - (600.0 - 100.0)).abs() < 1e-3, "{}", mesh.area_facing_up());
            let (mut walls, mut wall_area) = (0, 0.0);
            for (t, n) in mesh.triangles() {
                let geometric = (t[1] - t[0]).cross(t[2] - t[0]);
                assert!(geometric.normalize().dot(n) > 0.999, "winding {t:?} against normal {n}");
                if n.y.abs() < 1e-6 {
                    walls += 1;
                    wall_area += 0.5 * geometric.length();
                    let mid = (t[0] + t[1] + t[2]) / 3.0;
                    let out = Vec2::new(mid.x + 0.05 * n.x, mid.z + 0.05 * n.z);
                    let solid = inside(&outer, out) && !inside(&yard, out);
                    assert!(!solid, "wall {t:?} faces into the building ({flip_outer}, {flip_yard})");
                }
            }
            assert_eq!(walls, 2 * 8);
            assert!((wall_area - 12.0 * (100.0 + 40.0)).abs() < 1e-2, "{wall_area}");
        }
    }

    /// Ground polygons face up, and two calls with one colour and material share one mesh.
    #[test]
    fn ground_polygons_face_up_and_merge_by_material() {
        let mut s = Statics::default();
        let grey = [0.5; 3];
        s.ground_polygon(&rect(0.0, 0.0, 4.0, 3.0), &[], 0.0, grey, Material::Paving).unwrap();
        s.ground_polygon(&[Vec2::ZERO, Vec2::new(0.0, 2.0), Vec2::new(2.0, 0.0)], &[], 0.0, grey, Material::Paving)
            .unwrap();
        s.ground_polygon(&rect(0.0, 0.0, 1.0, 1.0), &[], 0.0, grey, Material::Asphalt).unwrap();
        assert_eq!(s.meshes.len(), 2);
        assert!((s.meshes[0].area_facing_up() - 14.0).abs() < 1e-4);
        assert!(
            s.meshes
                .iter()
                .flat_map(|m| m.triangles())
                .all(|(t, n)| n == Vec3::Y && (t[1] - t[0]).cross(t[2] - t[0]).y > 0.0)
        );
        assert!(s.ground_polygon(&[Vec2::ZERO, Vec2::X], &[], 0.0, grey, Material::Plain).is_err());
    }

    /// Every triangle of every unit mesh faces outwards (counter-clockwise seen from outside).
    #[test]
    fn unit_meshes_wind_outwards() {
        for shape in UNIT_MESHES {
            let (v, idx) = unit_mesh(shape);
            let centre = match shape {
                UnitMesh::Cylinder => Vec3::new(0.0, 0.5, 0.0),
                _ => Vec3::ZERO,
            };
            for t in idx.chunks(3) {
                let p = |i: u32| Vec3::new(v[i as usize][0], v[i as usize][1], v[i as usize][2]);
                let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
                let n = (b - a).cross(c - a);
                if n.length() < 1e-6 {
                    continue; // pole triangles of the sphere
                }
                assert!(n.dot((a + b + c) / 3.0 - centre) > 0.0, "{shape:?} triangle {t:?} faces inwards");
            }
        }
    }
}
