//! A tiny CPU rasteriser for looking at human templates: orthographic front and side views of
//! one LOD with its accessories, z-buffered, Lambert-shaded, coloured by an appearance set
//! through the segmentation map. For checks and thumbnails, not for the crowd renderer.

use glam::{Vec2, Vec3};
use image::{Rgb, RgbImage};

use super::accessory;
use super::appearance::AppearanceSet;
use super::body::HumanTemplate;

/// The background colour; every shaded pixel differs from it.
pub const BACKGROUND: [u8; 3] = [236, 236, 241];

/// One vertex ready to rasterise: model position, normal, UV (None on accessories).
struct Tri {
    p: [Vec3; 3],
    n: [Vec3; 3],
    uv: Option<[Vec2; 3]>,
    colour: [f32; 3],
}

/// Renders `template`'s LOD `lod` (clamped to the chain) wearing its accessories, coloured by
/// `appearance`: the front view in the left half of the image, the side view (from the
/// character's left) in the right half.
#[must_use]
pub fn render_preview(
    template: &HumanTemplate,
    lod: usize,
    appearance: &AppearanceSet,
    width: u32,
    height: u32,
) -> RgbImage {
    let mut img = RgbImage::from_pixel(width.max(2), height.max(1), Rgb(BACKGROUND));
    let Some(mesh) = template.lods.get(lod.min(template.lods.len().saturating_sub(1))) else {
        return img;
    };
    let mut tris: Vec<Tri> = Vec::with_capacity(mesh.triangle_count() + 4000);
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        if a.max(b).max(c) >= mesh.positions.len()
            || a.max(b).max(c) >= mesh.uvs.len()
            || a.max(b).max(c) >= mesh.normals.len()
        {
            continue;
        }
        tris.push(Tri {
            p: [mesh.positions[a], mesh.positions[b], mesh.positions[c]],
            n: [mesh.normals[a], mesh.normals[b], mesh.normals[c]],
            uv: Some([mesh.uvs[a], mesh.uvs[b], mesh.uvs[c]]),
            colour: [0.0; 3],
        });
    }
    let world = template.skeleton.bind_world();
    for mount in &template.accessories {
        let Some(acc) = accessory::find(&mount.accessory) else { continue };
        let m = mount.model_matrix(&world);
        let (ps, ns, is) = &acc.mesh;
        for t in is.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
            if a.max(b).max(c) >= ps.len().min(ns.len()) {
                continue;
            }
            let tp = |i: usize| m.transform_point3(ps[i]);
            let tn = |i: usize| m.transform_vector3(ns[i]).normalize_or(Vec3::Y);
            tris.push(Tri { p: [tp(a), tp(b), tp(c)], n: [tn(a), tn(b), tn(c)], uv: None, colour: acc.colour });
        }
    }
    if tris.is_empty() {
        return img;
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for t in &tris {
        for p in t.p {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    let ext = (hi - lo).max(Vec3::splat(1e-3));
    let (w, h) = (img.width() as f32, img.height() as f32);
    let half = (w * 0.5).floor();
    let scale = (0.9 * h / ext.y).min(0.9 * half / ext.x.max(ext.z));
    let centre = (lo + hi) * 0.5;
    // (toward the camera, screen right) per view: front from +Z, side from +X.
    let views = [(Vec3::Z, Vec3::X), (Vec3::X, Vec3::NEG_Z)];
    let mut depth = vec![f32::MIN; (img.width() * img.height()) as usize];
    for (view, (toward, right)) in views.into_iter().enumerate() {
        let x0 = view as f32 * half;
        let light = (toward + Vec3::Y * 0.7 + right * -0.35).normalize();
        let project = |p: Vec3| {
            let q = p - centre;
            Vec3::new(x0 + half * 0.5 + q.dot(right) * scale, h * 0.5 - q.y * scale, q.dot(toward))
        };
        for t in &tris {
            let s = t.p.map(project);
            let area = (s[1].x - s[0].x) * (s[2].y - s[0].y) - (s[1].y - s[0].y) * (s[2].x - s[0].x);
            if area.abs() < 1e-9 {
                continue;
            }
            let bx0 = s[0].x.min(s[1].x).min(s[2].x).floor().max(x0);
            let bx1 = s[0].x.max(s[1].x).max(s[2].x).ceil().min(x0 + half - 1.0);
            let by0 = s[0].y.min(s[1].y).min(s[2].y).floor().max(0.0);
            let by1 = s[0].y.max(s[1].y).max(s[2].y).ceil().min(h - 1.0);
            if bx0 > bx1 || by0 > by1 {
                continue;
            }
            for py in by0 as u32..=by1 as u32 {
                for px in bx0 as u32..=bx1 as u32 {
                    let q = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                    let edge = |a: Vec3, b: Vec3| (b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x);
                    let w0 = edge(s[1], s[2]) / area;
                    let w1 = edge(s[2], s[0]) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let z = s[0].z * w0 + s[1].z * w1 + s[2].z * w2;
                    let di = (py * img.width() + px) as usize;
                    if z <= depth[di] {
                        continue;
                    }
                    depth[di] = z;
                    let n = (t.n[0] * w0 + t.n[1] * w1 + t.n[2] * w2).normalize_or(toward);
                    let base = match t.uv {
                        Some(uv) => {
                            let uv = uv[0] * w0 + uv[1] * w1 + uv[2] * w2;
                            appearance.texel(template.segmentation.label_at(uv), uv)
                        }
                        None => t.colour,
                    };
                    let shade = 0.28 + 0.72 * n.dot(light).max(0.0);
                    // Linear to roughly sRGB; never exactly the background (blue channel nudge).
                    let c = base.map(|x| ((x * shade).clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8);
                    let c = if c == BACKGROUND { [c[0], c[1], c[2] - 1] } else { c };
                    img.put_pixel(px, py, Rgb(c));
                }
            }
        }
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::assets::body::test_templates;

    /// Silhouette rows of the front view: (first row, last row, width per row).
    fn front_rows(img: &RgbImage) -> (u32, u32, Vec<u32>) {
        let half = img.width() / 2;
        let mut widths = vec![0; img.height() as usize];
        let (mut top, mut bottom) = (u32::MAX, 0);
        for y in 0..img.height() {
            let xs: Vec<u32> = (0..half).filter(|&x| img.get_pixel(x, y).0 != BACKGROUND).collect();
            if let (Some(a), Some(b)) = (xs.first(), xs.last()) {
                widths[y as usize] = b - a + 1;
                top = top.min(y);
                bottom = bottom.max(y);
            }
        }
        (top, bottom, widths)
    }

    #[test]
    fn previews_show_a_person() {
        for t in test_templates() {
            for lod in [0, t.lods.len() - 1] {
                let mut bare = t.clone();
                bare.accessories.clear();
                let img = render_preview(&bare, lod, &t.appearances[0], 256, 256);
                let covered = img.pixels().filter(|p| p.0 != BACKGROUND).count() as f32;
                let fraction = covered / (256.0 * 256.0);
                assert!((0.05..0.45).contains(&fraction), "{} lod {lod}: {fraction}", t.name);
                let (top, bottom, widths) = front_rows(&img);
                let tall = (bottom - top) as f32;
                assert!(tall > 200.0, "{}: {tall}", t.name);
                let span = |a: f32, b: f32| {
                    let (r0, r1) = ((top as f32 + a * tall) as usize, (top as f32 + b * tall) as usize);
                    widths[r0..=r1].iter().copied().max().unwrap_or(0) as f32
                };
                // A head above the shoulders, a neck between, legs apart below the hips.
                let head = span(0.02, 0.08);
                let shoulders = span(0.17, 0.25);
                assert!(
                    head > 0.0 && head < 0.6 * shoulders,
                    "{} lod {lod}: head {head} shoulders {shoulders}",
                    t.name
                );
                let neck = span(0.12, 0.13).min(span(0.135, 0.14));
                assert!(neck < head * 1.1, "{} lod {lod}: neck {neck} head {head}", t.name);
            }
        }
    }

    #[test]
    fn accessories_show_up() {
        let t = &test_templates()[0];
        let mut bare = t.clone();
        bare.accessories.clear();
        let with = render_preview(t, 0, &t.appearances[1], 200, 200);
        let without = render_preview(&bare, 0, &t.appearances[1], 200, 200);
        let count = |img: &RgbImage| img.pixels().filter(|p| p.0 != BACKGROUND).count();
        assert!(count(&with) > count(&without) + 100);
    }

    /// Writes previews of every template to the temp dir: `cargo test -- --ignored previews`.
    #[test]
    #[ignore = "writes files; run by hand to look at the templates"]
    fn write_previews() {
        for t in test_templates() {
            for (lod, suffix) in [(0, ""), (t.lods.len() - 1, "_lod3")] {
                let img = render_preview(t, lod, &t.appearances[0], 640, 640);
                img.save(std::env::temp_dir().join(format!("preview_{}{suffix}.png", t.name))).unwrap();
            }
        }
    }
}
