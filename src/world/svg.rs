//! An SVG drawing of a placed world (a city, a stretch of street): buildings, the cells'
//! polygons, static obstacles and every exogenous trajectory, coloured by phase.

use std::fmt::Write;

use glam::DVec2;

use super::population::Placed;
use crate::patch::Outline;

/// Draws `placed` (and `buildings`, world metres) at `scale` pixels per metre.
#[must_use]
pub fn world_svg(placed: &[Placed], buildings: &[Vec<DVec2>], title: &str, scale: f64) -> String {
    let mut lo = DVec2::INFINITY;
    let mut hi = DVec2::NEG_INFINITY;
    for p in placed {
        for v in p.patch.polygon.vertices() {
            lo = lo.min(p.origin + v.as_dvec2());
            hi = hi.max(p.origin + v.as_dvec2());
        }
    }
    for b in buildings {
        for v in b {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (DVec2::ZERO, DVec2::ONE);
    }
    let pad = 20.0;
    let size = (hi - lo) * scale + DVec2::splat(2.0 * pad);
    let map = |p: DVec2| -> String {
        let q = DVec2::new(pad + (p.x - lo.x) * scale, pad + (hi.y - p.y) * scale);
        format!("{:.1},{:.1}", q.x, q.y)
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="12">"#,
        w = size.x,
        h = size.y + 20.0
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for b in buildings {
        let pts: Vec<String> = b.iter().map(|v| map(*v)).collect();
        let _ = writeln!(s, r##"<polygon points="{}" fill="#9a9a9a" stroke="#555" stroke-width="1"/>"##, pts.join(" "));
    }
    for p in placed {
        let pts: Vec<String> = p.patch.polygon.vertices().iter().map(|v| map(p.origin + v.as_dvec2())).collect();
        let _ = writeln!(
            s,
            r##"<polygon points="{}" fill="#f4f1e8" stroke="#b0a890" stroke-width="0.8"/>"##,
            pts.join(" ")
        );
        for o in &p.patch.statics {
            match &o.shape {
                Outline::Circle { centre, radius } => {
                    let c = map(p.origin + centre.as_dvec2());
                    let (cx, cy) = c.split_once(',').unwrap_or(("0", "0"));
                    let _ = writeln!(
                        s,
                        r##"<circle cx="{cx}" cy="{cy}" r="{:.1}" fill="#5a7d4a"/>"##,
                        f64::from(*radius) * scale
                    );
                }
                Outline::Polygon(v) => {
                    let pts: Vec<String> = v.iter().map(|q| map(p.origin + q.as_dvec2())).collect();
                    let _ = writeln!(s, r##"<polygon points="{}" fill="#7a6a5a"/>"##, pts.join(" "));
                }
            }
        }
    }
    for p in placed {
        let period = p.patch.period();
        for tr in &p.patch.trajectories {
            let pts: Vec<String> = tr.points.iter().map(|v| map(p.origin + v.as_dvec2())).collect();
            let hue = (crate::time::phase(tr.t_start, period) / period * 300.0) as f32;
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="hsl({hue:.0},85%,45%)" stroke-width="1.2" stroke-opacity="0.8"/>"#,
                pts.join(" ")
            );
        }
    }
    let title = title.replace('&', "&amp;").replace('<', "&lt;");
    let _ = writeln!(s, r#"<text x="{pad}" y="{:.0}">{title}</text>"#, size.y + 12.0);
    s.push_str("</svg>\n");
    s
}
