//! Ground patches and static objects: unit meshes (box, sphere, cylinder) instanced with a
//! model matrix, a colour and a material (the ground's procedural texture).

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Ground materials (procedural in `static.wgsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Material {
    /// The instance's colour alone; with ground detail off every material is drawn so.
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

/// The static scene: instances per shape.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Statics {
    /// Instances of the unit box: grounds, blocks, benches.
    pub boxes: Vec<StaticInstance>,
    /// Instances of the unit sphere (lamp heads, tree crowns).
    pub spheres: Vec<StaticInstance>,
    /// Instances of the unit cylinder (lamp poles, tree trunks).
    pub cylinders: Vec<StaticInstance>,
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

    /// Whether there is no instance of any shape (nothing static to draw).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty() && self.spheres.is_empty() && self.cylinders.is_empty()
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
