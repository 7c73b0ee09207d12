//! The body as primitives (book 7.2.1): tapered capsules and ellipsoids laid along the
//! bind-pose skeleton, smooth-unioned into a signed distance field, one UV chart per body
//! part, and the per-point questions the mesher asks of them (part, skin weights, region).

use glam::{Vec2, Vec3};

use super::super::landmarks::head_centre;
use super::super::regions::{BOTTOM, HAIR, SHOES, SKIN, TOP};
use super::super::skeleton::{HumanKind, Proportions, Skeleton, Transform};

/// Body parts; each has its own UV chart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Part {
    Head,
    Torso,
    ArmL,
    ArmR,
    HandL,
    HandR,
    LegL,
    LegR,
    FootL,
    FootR,
}

pub(super) const PARTS: [Part; 10] = [
    Part::Head,
    Part::Torso,
    Part::ArmL,
    Part::ArmR,
    Part::HandL,
    Part::HandR,
    Part::LegL,
    Part::LegR,
    Part::FootL,
    Part::FootR,
];

#[derive(Clone, Copy, Debug)]
enum PrimShape {
    /// A capsule whose radius goes linearly from `ra` at `a` to `rb` at `b`.
    Cone {
        a: Vec3,
        b: Vec3,
        ra: f32,
        rb: f32,
    },
    Ellipsoid {
        c: Vec3,
        r: Vec3,
    },
}

impl PrimShape {
    fn distance(&self, p: Vec3) -> f32 {
        match *self {
            PrimShape::Cone { a, b, ra, rb } => {
                let ba = b - a;
                let l2 = ba.length_squared();
                let t = if l2 > 1e-12 { ((p - a).dot(ba) / l2).clamp(0.0, 1.0) } else { 0.0 };
                (p - (a + ba * t)).length() - (ra + (rb - ra) * t)
            }
            PrimShape::Ellipsoid { c, r } => {
                // Quílez's bound-ish ellipsoid distance: exact on the surface, good nearby.
                let q = p - c;
                let k0 = (q / r).length();
                let k1 = (q / (r * r)).length();
                if k1 < 1e-9 { -r.min_element() } else { k0 * (k0 - 1.0) / k1 }
            }
        }
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            PrimShape::Cone { a, b, ra, rb } => {
                (a.min(b) - Vec3::splat(ra.max(rb)), a.max(b) + Vec3::splat(ra.max(rb)))
            }
            PrimShape::Ellipsoid { c, r } => (c - r, c + r),
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Prim {
    shape: PrimShape,
    /// Smooth-union radius with what came before.
    pub(super) k: f32,
    joint: u16,
    part: Part,
    pub(super) lo: Vec3,
    pub(super) hi: Vec3,
}

/// Polynomial smooth minimum (Quílez).
fn smin(a: f32, b: f32, k: f32) -> f32 {
    if k <= 1e-9 {
        return a.min(b);
    }
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

/// A UV chart: cylindrical about `axis` (spherical for the head), into `rect` = (u0, v0, w, h).
#[derive(Clone, Copy, Debug)]
pub(super) struct Chart {
    origin: Vec3,
    axis: Vec3,
    e1: Vec3,
    e2: Vec3,
    len: f32,
    spherical: bool,
    pub(super) rect: [f32; 4],
}

impl Chart {
    fn new(origin: Vec3, axis: Vec3, front: Vec3, len: f32, spherical: bool, rect: [f32; 4]) -> Self {
        let axis = axis.normalize_or(Vec3::Y);
        let e1 = (front - axis * front.dot(axis)).normalize_or(axis.any_orthonormal_vector());
        Chart { origin, axis, e1, e2: axis.cross(e1), len: len.max(1e-4), spherical, rect }
    }

    /// Angle about the axis in (-π, π] (seam at -e1) and height along it in [0, 1].
    pub(super) fn coords(&self, p: Vec3) -> (f32, f32) {
        let d = p - self.origin;
        let angle = d.dot(self.e2).atan2(d.dot(self.e1));
        let t = if self.spherical {
            let l = d.length();
            if l > 1e-9 { (d.dot(self.axis) / l).clamp(-1.0, 1.0).acos() / std::f32::consts::PI } else { 0.5 }
        } else {
            (d.dot(self.axis) / self.len).clamp(0.0, 1.0)
        };
        (angle, t)
    }

    pub(super) fn uv(&self, angle: f32, t: f32) -> Vec2 {
        let [u0, v0, w, h] = self.rect;
        // A small margin keeps bilinear lookups inside the chart.
        let (pu, pv) = (0.01_f32.min(0.2 * w), 0.01_f32.min(0.2 * h));
        let a = ((angle + std::f32::consts::PI) / std::f32::consts::TAU).clamp(0.0, 1.0);
        Vec2::new(u0 + pu + a * (w - 2.0 * pu), v0 + pv + t.clamp(0.0, 1.0) * (h - 2.0 * pv))
    }
}

/// The body of one template: its primitives, charts and the levels used by the segmentation.
pub(super) struct BodyModel {
    pub(super) prims: Vec<Prim>,
    pub(super) charts: [Chart; 10],
    pub(super) cell: f32,
    ground_k: f32,
    sigma: f32,
    kind: HumanKind,
    head_c: Vec3,
    head_r: f32,
    neck_y: f32,
    neck_half_width: f32,
    waist_y: f32,
    shoe_y: f32,
    sleeve: f32,
}

/// What every primitive is sized by.
#[derive(Clone, Copy, Debug)]
struct Measures {
    h: f32,
    /// Scale to the reference height (1.78 m).
    s: f32,
    g: f32,
    gs: f32,
    rh: f32,
    woman: bool,
}

impl Measures {
    fn of(kind: HumanKind, p: &Proportions) -> Self {
        let h = p.height;
        let s = h / 1.78;
        // Girth thins a child less than proportionally: its limbs would be sticks otherwise.
        let g = p.girth.powf(0.6);
        let gs = g.sqrt();
        let rh = p.head_radius;
        let woman = kind == HumanKind::Woman;
        Measures { h, s, g, gs, rh, woman }
    }
}

/// Heights the torso sets and the head, the charts and the segmentation levels reuse.
#[derive(Clone, Copy, Debug)]
struct Levels {
    hip_y: f32,
    neck_y: f32,
    head_c: Vec3,
}

fn cone(a: Vec3, b: Vec3, ra: f32, rb: f32) -> PrimShape {
    PrimShape::Cone { a, b, ra, rb }
}

fn ell(c: Vec3, r: Vec3) -> PrimShape {
    PrimShape::Ellipsoid { c, r }
}

/// Lays the primitives down part by part, in order, and finds joints by name.
struct Builder<'a> {
    sk: &'a Skeleton,
    world: Vec<Transform>,
    prims: Vec<Prim>,
}

impl Builder<'_> {
    /// Bind-pose position of the joint `name` (the origin if there is none).
    fn at(&self, name: &str) -> Vec3 {
        self.sk.find(name).map_or(Vec3::ZERO, |i| self.world[usize::from(i)].translation)
    }

    fn id(&self, name: &str) -> u16 {
        self.sk.find(name).unwrap_or(0)
    }

    fn add(&mut self, shape: PrimShape, k: f32, joint: u16, part: Part) {
        let (lo, hi) = shape.bounds();
        self.prims.push(Prim { shape, k, joint, part, lo, hi });
    }

    fn torso(&mut self, p: &Proportions, m: &Measures) -> Levels {
        let Measures { h, s, g, gs, rh, woman } = *m;
        // Torso: pelvis, belly, chest, shoulders. A woman has a narrower waist, wider hips.
        let hip_y = self.at("pelvis").y;
        let chest_y = self.at("spine_03").y;
        let neck_y = self.at("neck").y;
        let (waist_f, hip_f): (f32, f32) = if woman { (0.8, 1.12) } else { (1.0, 1.0) };
        let pelvis_j = self.id("pelvis");
        self.add(
            ell(
                Vec3::new(0.0, hip_y - 0.005 * h, -0.01 * s),
                Vec3::new((p.hip_half_width + 0.07 * s * g) * hip_f.sqrt(), 0.085 * h, 0.095 * s * g),
            ),
            0.0,
            pelvis_j,
            Part::Torso,
        );
        for x in [1.0_f32, -1.0] {
            self.add(
                ell(
                    Vec3::new(x * 0.065 * s * hip_f, hip_y - 0.03 * h, -0.045 * s),
                    Vec3::new(0.075 * hip_f, 0.07, 0.065) * s * g,
                ),
                0.03 * s,
                pelvis_j,
                Part::Torso,
            );
        }
        self.add(
            ell(Vec3::new(0.0, hip_y + 0.1 * h, 0.0), Vec3::new(0.145 * waist_f, 0.11, 0.09 * waist_f.sqrt()) * s * g),
            0.06 * s,
            self.id("spine_01"),
            Part::Torso,
        );
        let chest_c = Vec3::new(0.0, chest_y - 0.02 * h, -0.005 * s);
        self.add(
            ell(chest_c, Vec3::new(p.shoulder_half_width * 0.84, 0.1 * h, 0.1 * s * g)),
            0.06 * s,
            self.id("spine_03"),
            Part::Torso,
        );
        if woman {
            for x in [1.0_f32, -1.0] {
                self.add(
                    ell(Vec3::new(x * 0.055 * s, chest_y - 0.055 * h, 0.05 * s), Vec3::new(0.06, 0.055, 0.055) * s * g),
                    0.03 * s,
                    self.id("spine_03"),
                    Part::Torso,
                );
            }
        }
        let neck_base = Vec3::new(0.0, neck_y - 0.02 * h, -0.015 * s);
        let head_c = head_centre(p);
        self.add(
            cone(neck_base, head_c + Vec3::new(0.0, -0.55 * rh, -0.15 * rh), 0.062 * s * gs, 0.052 * s * gs),
            0.03 * s,
            self.id("neck"),
            Part::Torso,
        );
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let shoulder = self.at(&format!("upper_arm_{side}"));
            // Trapezius and deltoid: the slope from the neck to the shoulder.
            self.add(
                cone(
                    neck_base + Vec3::new(0.0, -0.01 * h, 0.0),
                    shoulder + Vec3::new(-x * 0.015 * s, 0.015 * h, 0.0),
                    0.055 * s * g,
                    0.05 * s * g,
                ),
                0.04 * s,
                self.id(&format!("clavicle_{side}")),
                Part::Torso,
            );
        }
        Levels { hip_y, neck_y, head_c }
    }

    fn head(&mut self, m: &Measures, head_c: Vec3) {
        let Measures { s, rh, .. } = *m;
        // Head: skull, back of the skull, jaw and chin, brow, nose, ears.
        let head_j = self.id("head");
        self.add(ell(head_c, Vec3::new(0.76, 1.0, 0.9) * rh), 0.03 * s, head_j, Part::Head);
        self.add(
            ell(head_c + Vec3::new(0.0, 0.12 * rh, -0.12 * rh), Vec3::new(0.78, 0.88, 0.88) * rh),
            0.03 * s,
            head_j,
            Part::Head,
        );
        self.add(
            ell(head_c + Vec3::new(0.0, -0.52 * rh, 0.25 * rh), Vec3::new(0.52, 0.45, 0.6) * rh),
            0.05 * rh,
            self.id("jaw"),
            Part::Head,
        );
        self.add(
            ell(head_c + Vec3::new(0.0, 0.3 * rh, 0.7 * rh), Vec3::new(0.62, 0.14, 0.22) * rh),
            0.1 * rh,
            head_j,
            Part::Head,
        );
        self.add(
            cone(
                head_c + Vec3::new(0.0, 0.1 * rh, 0.86 * rh),
                head_c + Vec3::new(0.0, -0.22 * rh, 1.0 * rh),
                0.06 * rh,
                0.12 * rh,
            ),
            0.12 * rh,
            head_j,
            Part::Head,
        );
        for x in [1.0_f32, -1.0] {
            self.add(
                ell(head_c + Vec3::new(x * 0.74 * rh, -0.05 * rh, -0.05 * rh), Vec3::new(0.15, 0.28, 0.18) * rh),
                0.06 * rh,
                head_j,
                Part::Head,
            );
        }
    }

    fn arms(&mut self, m: &Measures) {
        let Measures { h, s, g, gs, .. } = *m;
        // Arms, hands and fingers.
        let mut hand_len = 0.1 * h;
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let (arm, hand) = if x > 0.0 { (Part::ArmL, Part::HandL) } else { (Part::ArmR, Part::HandR) };
            let sh = self.at(&format!("upper_arm_{side}"));
            let el = self.at(&format!("lower_arm_{side}"));
            let wr = self.at(&format!("hand_{side}"));
            let down = (wr - el).normalize_or(Vec3::NEG_Y);
            hand_len = (self.at(&format!("middle_03_{side}")) - wr).length() / 0.82;
            self.add(cone(sh, el, 0.05 * s * g, 0.038 * s * g), 0.03 * s, self.id(&format!("upper_arm_{side}")), arm);
            self.add(cone(el, wr, 0.039 * s * g, 0.026 * s * g), 0.02 * s, self.id(&format!("lower_arm_{side}")), arm);
            self.add(
                ell(wr + down * 0.24 * hand_len, Vec3::new(0.017 * s * gs, 0.26 * hand_len, 0.042 * s * gs)),
                0.015 * s,
                self.id(&format!("hand_{side}")),
                hand,
            );
            for finger in ["thumb", "index", "middle", "ring", "pinky"] {
                let j: Vec<Vec3> = (1..=3).map(|k| self.at(&format!("{finger}_0{k}_{side}"))).collect();
                let tip = j[2] + (j[2] - j[1]) * 0.9;
                let rf = (0.0085 * s * gs).max(0.0075)
                    * if finger == "thumb" {
                        1.2
                    } else if finger == "pinky" {
                        0.85
                    } else {
                        1.0
                    };
                let ends = [j[0], j[1], j[2], tip];
                for k in 0..3 {
                    let r0 = rf * (1.0 - 0.05 * k as f32);
                    self.add(
                        cone(ends[k], ends[k + 1], r0, r0 * 0.95),
                        0.005 * s,
                        self.id(&format!("{finger}_0{}_{side}", k + 1)),
                        hand,
                    );
                }
            }
        }
        let _ = hand_len;
    }

    fn legs(&mut self, m: &Measures) {
        let Measures { h, s, g, gs, woman, .. } = *m;
        // Legs and feet (shoes: a heel, an instep and a toe box, cut flat by the ground).
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let (leg, foot) = if x > 0.0 { (Part::LegL, Part::FootL) } else { (Part::LegR, Part::FootR) };
            let hp = self.at(&format!("thigh_{side}"));
            let kn = self.at(&format!("calf_{side}"));
            let an = self.at(&format!("foot_{side}"));
            let to = self.at(&format!("toes_{side}"));
            let thigh_r = if woman { 0.087 } else { 0.083 };
            // The thigh starts a little inside and below the hip joint, so its rounded top
            // disappears into the pelvis instead of bulging out at the side.
            let top = hp + Vec3::new(-x * 0.015 * s, -0.02 * h, 0.0);
            self.add(cone(top, kn, thigh_r * s * g, 0.052 * s * g), 0.05 * s, self.id(&format!("thigh_{side}")), leg);
            self.add(cone(kn, an, 0.05 * s * g, 0.032 * s * g), 0.02 * s, self.id(&format!("calf_{side}")), leg);
            self.add(
                ell(kn + (an - kn) * 0.3 + Vec3::new(0.0, 0.0, -0.018 * s), Vec3::new(0.045 * g, 0.1, 0.045 * g) * s),
                0.03 * s,
                self.id(&format!("calf_{side}")),
                leg,
            );
            let foot_j = self.id(&format!("foot_{side}"));
            self.add(
                ell(Vec3::new(an.x, 0.03 * s, an.z - 0.03 * s), Vec3::new(0.038, 0.042, 0.045) * s * gs),
                0.02 * s,
                foot_j,
                foot,
            );
            self.add(
                cone(
                    Vec3::new(an.x, 0.04 * s, an.z - 0.01 * s),
                    Vec3::new(to.x, 0.026 * s, to.z),
                    0.036 * s * gs,
                    0.03 * s * gs,
                ),
                0.02 * s,
                foot_j,
                foot,
            );
            self.add(
                ell(Vec3::new(to.x, 0.024 * s, to.z + 0.012 * s), Vec3::new(0.043, 0.032, 0.05) * s * gs),
                0.02 * s,
                self.id(&format!("toes_{side}")),
                foot,
            );
        }
    }

    fn charts(&self, m: &Measures, levels: &Levels) -> [Chart; 10] {
        let Measures { h, s, .. } = *m;
        let Levels { hip_y, neck_y, head_c } = *levels;
        // Charts, packed into the unit square.
        let mut charts = [Chart::new(Vec3::ZERO, Vec3::Y, Vec3::Z, 1.0, false, [0.0, 0.0, 1.0, 1.0]); 10];
        charts[0] = Chart::new(head_c, Vec3::NEG_Y, Vec3::Z, 1.0, true, [0.5, 0.0, 0.5, 0.45]);
        let torso_top = neck_y + 0.05 * h;
        let torso_bottom = hip_y - 0.1 * h;
        charts[1] = Chart::new(
            Vec3::new(0.0, torso_top, 0.0),
            Vec3::NEG_Y,
            Vec3::Z,
            torso_top - torso_bottom,
            false,
            [0.0, 0.0, 0.5, 0.45],
        );
        for (i, (side, x)) in [("l", 1.0_f32), ("r", -1.0)].into_iter().enumerate() {
            let sh = self.at(&format!("upper_arm_{side}"));
            let wr = self.at(&format!("hand_{side}"));
            let fi = self.at(&format!("middle_03_{side}"));
            let out = Vec3::new(x, 0.0, 0.0);
            charts[2 + i] =
                Chart::new(sh, wr - sh, out, (wr - sh).length(), false, [0.5 + 0.125 * i as f32, 0.45, 0.125, 0.4]);
            charts[4 + i] = Chart::new(
                wr,
                fi - wr,
                out,
                (fi - wr).length() * 1.3,
                false,
                [0.75 + 0.125 * i as f32, 0.45, 0.125, 0.2],
            );
            let hp = self.at(&format!("thigh_{side}"));
            let an = self.at(&format!("foot_{side}"));
            charts[6 + i] = Chart::new(hp, an - hp, out, (an - hp).length(), false, [0.25 * i as f32, 0.45, 0.25, 0.4]);
            let heel = Vec3::new(an.x, 0.03 * s, an.z - 0.08 * s);
            charts[8 + i] =
                Chart::new(heel, Vec3::Z, Vec3::Y, 0.3 * s, false, [0.75 + 0.125 * i as f32, 0.65, 0.125, 0.2]);
        }
        charts
    }
}

impl BodyModel {
    pub(super) fn new(kind: HumanKind, p: &Proportions, sk: &Skeleton) -> Self {
        let mut b = Builder { sk, world: sk.bind_world(), prims: Vec::with_capacity(80) };
        let m = Measures::of(kind, p);
        // The order matters: each primitive is smooth-unioned with those before it.
        let levels = b.torso(p, &m);
        b.head(&m, levels.head_c);
        b.arms(&m);
        b.legs(&m);
        let charts = b.charts(&m, &levels);
        let Measures { h, s, gs, rh, .. } = m;
        let Levels { hip_y, neck_y, head_c } = levels;
        let shoe_y = b.at("foot_l").y + 0.02 * h;
        BodyModel {
            prims: b.prims,
            charts,
            cell: 0.0085 * s,
            ground_k: 0.006 * s,
            sigma: 0.013 * s,
            kind,
            head_c,
            head_r: rh,
            neck_y: neck_y - 0.015 * h,
            neck_half_width: 0.075 * s * gs,
            waist_y: hip_y + 0.06 * h,
            shoe_y,
            sleeve: 0.42,
        }
    }

    pub(super) fn sdf_with(&self, p: Vec3, list: impl Iterator<Item = usize>) -> f32 {
        let mut d = 1e3_f32;
        for i in list {
            let prim = &self.prims[i];
            d = smin(d, prim.shape.distance(p), prim.k);
        }
        // The ground cuts the soles flat.
        -smin(-d, p.y, self.ground_k)
    }

    fn sdf(&self, p: Vec3) -> f32 {
        self.sdf_with(p, 0..self.prims.len())
    }

    pub(super) fn normal(&self, p: Vec3) -> Vec3 {
        let e = 0.25 * self.cell;
        let g = Vec3::new(
            self.sdf(p + Vec3::X * e) - self.sdf(p - Vec3::X * e),
            self.sdf(p + Vec3::Y * e) - self.sdf(p - Vec3::Y * e),
            self.sdf(p + Vec3::Z * e) - self.sdf(p - Vec3::Z * e),
        );
        g.normalize_or(Vec3::Y)
    }

    /// Distances of `p` to every primitive.
    pub(super) fn distances(&self, p: Vec3) -> Vec<f32> {
        self.prims.iter().map(|prim| prim.shape.distance(p)).collect()
    }

    /// The part whose primitive is nearest.
    pub(super) fn part_of(&self, d: &[f32]) -> Part {
        let mut best = (f32::MAX, Part::Torso);
        for (prim, &di) in self.prims.iter().zip(d) {
            if di < best.0 {
                best = (di, prim.part);
            }
        }
        best.1
    }

    /// Skin weights: a Gaussian of each primitive's distance beyond the nearest one, summed per
    /// joint, top four, normalised. Where two bones' shapes meet (a joint), both weigh in.
    pub(super) fn skin(&self, d: &[f32]) -> ([u16; 4], [f32; 4]) {
        let dmin = d.iter().copied().fold(f32::MAX, f32::min);
        let mut acc: Vec<(u16, f32)> = Vec::with_capacity(8);
        for (prim, &di) in self.prims.iter().zip(d) {
            let x = (di - dmin) / self.sigma;
            if x > 3.0 {
                continue;
            }
            let w = (-x * x).exp();
            match acc.iter_mut().find(|(j, _)| *j == prim.joint) {
                Some(e) => e.1 += w,
                None => acc.push((prim.joint, w)),
            }
        }
        acc.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        acc.truncate(4);
        let top = acc.first().map_or(0.0, |e| e.1);
        acc.retain(|e| e.1 >= 0.02 * top);
        let sum: f32 = acc.iter().map(|e| e.1).sum();
        let mut joints = [0u16; 4];
        let mut weights = [0f32; 4];
        if acc.is_empty() || sum <= 0.0 {
            weights[0] = 1.0;
            return (joints, weights);
        }
        for (k, (j, w)) in acc.iter().enumerate() {
            joints[k] = *j;
            weights[k] = w / sum;
        }
        // Put the rounding error on the largest weight so the sum is 1 to the last bit or so.
        let err = 1.0 - weights.iter().sum::<f32>();
        weights[0] += err;
        (joints, weights)
    }

    /// The region label at `p` on the part `part`.
    pub(super) fn region(&self, part: Part, p: Vec3) -> u8 {
        match part {
            Part::Head => {
                let q = (p - self.head_c) / self.head_r.max(1e-4);
                // Hair covers the crown and the back of the head; a woman's goes lower.
                let (line, low) = if self.kind == HumanKind::Woman { (0.05, -0.9) } else { (0.2, -0.55) };
                if q.y - 0.8 * q.z > line && q.y > low { HAIR } else { SKIN }
            }
            Part::Torso => {
                // A crew neckline: bare neck, covered shoulders.
                if p.y > self.neck_y && p.x.abs() < self.neck_half_width {
                    SKIN
                } else if p.y > self.waist_y {
                    TOP
                } else {
                    BOTTOM
                }
            }
            Part::ArmL | Part::ArmR => {
                let (_, t) = self.charts[part as usize].coords(p);
                if t < self.sleeve { TOP } else { SKIN }
            }
            Part::HandL | Part::HandR => SKIN,
            Part::LegL | Part::LegR => {
                if p.y < self.shoe_y {
                    SHOES
                } else {
                    BOTTOM
                }
            }
            Part::FootL | Part::FootR => SHOES,
        }
    }
}
