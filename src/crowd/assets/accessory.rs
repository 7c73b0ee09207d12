//! Accessories (book 7.2, ch. 3): small rigid meshes (hat, glasses, backpack) attached to a
//! joint of a template. Each template has its own offset matrix per accessory — the book's
//! accessory tables — so one hat mesh fits a man, a woman and a child (smaller and lower).

use glam::{Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::landmarks::{chest_half_depth, head_centre};
use super::skeleton::{HumanKind, Proportions, Skeleton, Transform};

/// Mesh as (positions, normals, triangle indices), in the accessory's own frame, metres, sized
/// for the man template.
pub type AccessoryMesh = (Vec<Vec3>, Vec<Vec3>, Vec<u32>);

/// A rigid accessory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Accessory {
    /// Name the accessory tables refer to it by (`"hat"`, `"glasses"`, `"backpack"`).
    pub name: String,
    /// Default colour (linear RGB) for previews.
    pub colour: [f32; 3],
    /// Its rigid mesh, in its own frame, metres, sized for the man template.
    pub mesh: AccessoryMesh,
}

/// One row of a template's accessory table: which accessory, on which joint, and the offset
/// from the joint's frame to the accessory's frame (includes the scale for this template).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccessoryMount {
    /// Name of the [`Accessory`].
    pub accessory: String,
    /// Index of the joint it rides on, in the template's skeleton.
    pub joint: u16,
    /// Joint frame to accessory frame, the template's scale included.
    pub offset: Mat4,
}

impl AccessoryMount {
    /// Model-space matrix of the accessory for the joints' world transforms `world`; the
    /// offset alone if the joint is missing.
    #[must_use]
    pub fn model_matrix(&self, world: &[Transform]) -> Mat4 {
        world.get(usize::from(self.joint)).map_or(self.offset, |t| t.to_mat4() * self.offset)
    }
}

pub const HAT: &str = "hat";
pub const GLASSES: &str = "glasses";
pub const BAG: &str = "backpack";

/// All accessories.
#[must_use]
pub fn library() -> Vec<Accessory> {
    vec![hat(), glasses(), backpack()]
}

/// The accessory called `name`.
#[must_use]
pub fn find(name: &str) -> Option<Accessory> {
    library().into_iter().find(|a| a.name == name)
}

/// The accessory table of a template: offsets fitted to its head and chest.
#[must_use]
pub fn mounts(kind: HumanKind, p: &Proportions, skeleton: &Skeleton) -> Vec<AccessoryMount> {
    let world = skeleton.bind_world();
    let mut out = Vec::new();
    let s = p.height / 1.78;
    let head_scale = p.head_radius / 0.105;
    let hc = head_centre(p);
    if let Some(head) = skeleton.find("head") {
        let inv = world[usize::from(head)].to_mat4().inverse();
        // A child's hat sits lower on its relatively larger head.
        let hat_y = if kind == HumanKind::Child { 0.52 } else { 0.6 };
        let hat_at = hc + Vec3::new(0.0, hat_y * p.head_radius, -0.06 * p.head_radius);
        let tilt = Quat::from_rotation_x(-0.08);
        out.push(AccessoryMount {
            accessory: HAT.into(),
            joint: head,
            offset: inv * Mat4::from_scale_rotation_translation(Vec3::splat(head_scale * 1.02), tilt, hat_at),
        });
        let glasses_at = hc + Vec3::new(0.0, 0.12 * p.head_radius, 0.95 * p.head_radius);
        out.push(AccessoryMount {
            accessory: GLASSES.into(),
            joint: head,
            offset: inv * Mat4::from_scale_rotation_translation(Vec3::splat(head_scale), Quat::IDENTITY, glasses_at),
        });
    }
    if let Some(chest) = skeleton.find("spine_03") {
        let cw = world[usize::from(chest)].translation;
        let scale = s * p.girth.sqrt();
        let bag_at = Vec3::new(0.0, cw.y - 0.05 * p.height, -chest_half_depth(kind, p) - 0.04 * scale);
        out.push(AccessoryMount {
            accessory: BAG.into(),
            joint: chest,
            offset: world[usize::from(chest)].to_mat4().inverse()
                * Mat4::from_scale_rotation_translation(Vec3::splat(scale), Quat::IDENTITY, bag_at),
        });
    }
    out
}

/// Accumulates triangles with per-face-group normals.
#[derive(Default)]
struct Builder {
    p: Vec<Vec3>,
    n: Vec<Vec3>,
    i: Vec<u32>,
}

impl Builder {
    fn vertex(&mut self, p: Vec3, n: Vec3) -> u32 {
        self.p.push(p);
        self.n.push(n.normalize_or(Vec3::Y));
        (self.p.len() - 1) as u32
    }

    /// An axis-aligned box, flat-shaded.
    fn cuboid(&mut self, c: Vec3, half: Vec3) {
        for axis in 0..3 {
            for sign in [1.0_f32, -1.0] {
                let mut n = Vec3::ZERO;
                n[axis] = sign;
                let (u, v) = (Vec3::from_array(unit((axis + 1) % 3)), Vec3::from_array(unit((axis + 2) % 3)));
                let (u, v) = if sign > 0.0 { (u, v) } else { (v, u) };
                let centre = c + n * half;
                let (hu, hv) = (u * half, v * half);
                let base = self.p.len() as u32;
                for q in [-hu - hv, hu - hv, hu + hv, -hu + hv] {
                    self.vertex(centre + q, n);
                }
                self.i.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
    }

    /// A capped cylinder about Y from `y0` to `y1`.
    fn cylinder(&mut self, c: Vec3, r: f32, y0: f32, y1: f32, segments: u32) {
        let seg = segments.max(3);
        let ring = |k: u32| {
            let a = std::f32::consts::TAU * k as f32 / seg as f32;
            Vec3::new(a.sin(), 0.0, a.cos())
        };
        let base = self.p.len() as u32;
        for k in 0..seg {
            let d = ring(k);
            self.vertex(c + d * r + Vec3::Y * y0, d);
            self.vertex(c + d * r + Vec3::Y * y1, d);
        }
        for k in 0..seg {
            let (a, b) = (base + 2 * k, base + 2 * ((k + 1) % seg));
            self.i.extend_from_slice(&[a, b, a + 1, b, b + 1, a + 1]);
        }
        for (y, n) in [(y1, Vec3::Y), (y0, Vec3::NEG_Y)] {
            let centre = self.vertex(c + Vec3::Y * y, n);
            let first = self.p.len() as u32;
            for k in 0..seg {
                self.vertex(c + ring(k) * r + Vec3::Y * y, n);
            }
            for k in 0..seg {
                let (a, b) = (first + k, first + (k + 1) % seg);
                if n.y > 0.0 {
                    self.i.extend_from_slice(&[centre, a, b]);
                } else {
                    self.i.extend_from_slice(&[centre, b, a]);
                }
            }
        }
    }

    /// A torus about Z (a ring seen from the front), centre `c`.
    fn torus(&mut self, c: Vec3, big: f32, small: f32, segs: u32, sides: u32) {
        let base = self.p.len() as u32;
        for i in 0..segs {
            let a = std::f32::consts::TAU * i as f32 / segs as f32;
            let d = Vec3::new(a.cos(), a.sin(), 0.0);
            for j in 0..sides {
                let b = std::f32::consts::TAU * j as f32 / sides as f32;
                let n = d * b.cos() + Vec3::Z * b.sin();
                self.vertex(c + d * big + n * small, n);
            }
        }
        for i in 0..segs {
            for j in 0..sides {
                let v = |i: u32, j: u32| base + (i % segs) * sides + (j % sides);
                let (a, b, c2, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
                self.i.extend_from_slice(&[a, b, c2, a, c2, d]);
            }
        }
    }

    fn finish(self) -> AccessoryMesh {
        (self.p, self.n, self.i)
    }
}

fn unit(axis: usize) -> [f32; 3] {
    let mut a = [0.0; 3];
    a[axis] = 1.0;
    a
}

/// A brimmed hat; its origin is the centre of the crown's base.
fn hat() -> Accessory {
    let mut b = Builder::default();
    b.cylinder(Vec3::ZERO, 0.088, -0.01, 0.085, 24);
    b.cylinder(Vec3::ZERO, 0.15, -0.012, -0.004, 32);
    Accessory { name: HAT.into(), colour: [0.25, 0.2, 0.16], mesh: b.finish() }
}

/// Glasses; the origin is the bridge, the lenses face +Z, the temples reach back to the ears.
fn glasses() -> Accessory {
    let mut b = Builder::default();
    for x in [1.0_f32, -1.0] {
        b.torus(Vec3::new(x * 0.034, 0.0, 0.0), 0.022, 0.0025, 20, 6);
        b.cuboid(Vec3::new(x * 0.068, 0.004, -0.004), Vec3::new(0.013, 0.003, 0.003));
        b.cuboid(Vec3::new(x * 0.081, 0.004, -0.055), Vec3::new(0.002, 0.003, 0.052));
    }
    b.cuboid(Vec3::new(0.0, 0.006, 0.0), Vec3::new(0.012, 0.0025, 0.0025));
    Accessory { name: GLASSES.into(), colour: [0.05, 0.05, 0.06], mesh: b.finish() }
}

/// A backpack; the origin is its centre, the wearer is on its +Z side.
fn backpack() -> Accessory {
    let mut b = Builder::default();
    b.cuboid(Vec3::ZERO, Vec3::new(0.13, 0.17, 0.055));
    b.cuboid(Vec3::new(0.0, -0.06, -0.065), Vec3::new(0.1, 0.08, 0.015));
    b.cuboid(Vec3::new(0.0, 0.18, 0.0), Vec3::new(0.04, 0.012, 0.012));
    Accessory { name: BAG.into(), colour: [0.2, 0.3, 0.22], mesh: b.finish() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accessories_are_valid_meshes() {
        let lib = library();
        assert!(lib.len() >= 3);
        for name in [HAT, GLASSES, BAG] {
            let a = find(name).unwrap();
            let (p, n, i) = &a.mesh;
            assert!(!i.is_empty() && i.len() % 3 == 0, "{name}");
            assert_eq!(p.len(), n.len());
            assert!(i.iter().all(|&k| (k as usize) < p.len()));
            assert!(p.iter().chain(n).all(|v| v.is_finite()));
            // Outward faces: the winding agrees with the stored normals.
            for t in i.chunks_exact(3) {
                let [a0, b0, c0] = [t[0], t[1], t[2]].map(|k| p[k as usize]);
                let fn_ = (b0 - a0).cross(c0 - a0);
                assert!(fn_.dot(n[t[0] as usize]) > -1e-9, "{name}");
            }
        }
    }

    #[test]
    fn hats_fit_each_template() {
        let mut hats = Vec::new();
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            let m = mounts(kind, &p, &s);
            assert!([HAT, GLASSES, BAG].iter().all(|n| m.iter().any(|x| x.accessory == *n)), "{kind:?}");
            let world = s.bind_world();
            let hat = m.iter().find(|x| x.accessory == HAT).unwrap();
            let mm = hat.model_matrix(&world);
            let base = mm.transform_point3(Vec3::ZERO);
            let rim = mm.transform_point3(Vec3::new(0.15, 0.0, 0.0));
            // On the head: near the top, centred.
            assert!(base.y > p.height - 0.6 * p.head_radius && base.y < p.height, "{kind:?} {base}");
            assert!(base.x.abs() < 1e-4);
            hats.push(((rim - base).length(), p.height - base.y));
            let glasses =
                m.iter().find(|x| x.accessory == GLASSES).unwrap().model_matrix(&world).transform_point3(Vec3::ZERO);
            assert!(glasses.z > 0.05 && glasses.y > p.height - 2.0 * p.head_radius, "{kind:?} {glasses}");
            let bag = m.iter().find(|x| x.accessory == BAG).unwrap().model_matrix(&world).transform_point3(Vec3::ZERO);
            assert!(bag.z < -chest_half_depth(kind, &p), "{kind:?} {bag}");
        }
        // The child's hat is smaller and sits lower (further below the top of its head, relative).
        assert!(hats[2].0 < hats[0].0 && hats[2].0 < hats[1].0, "{hats:?}");
    }
}
