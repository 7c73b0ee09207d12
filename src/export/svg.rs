//! An SVG drawing of one patch in the style of the book's Fig. 7.11: the polygon, each
//! pattern's crossings (inputs ▲ pointing in, outputs ●), obstacles, endogenous loops, and
//! the exogenous trajectories coloured by phase.

use std::fmt::Write;

use glam::Vec2;

use crate::patch::{Outline, Patch};

const SCALE: f32 = 60.0;
const PAD: f32 = 40.0;

/// Colour of phase `t / period` on a hue wheel (so phase 0 and π share a colour).
fn phase_colour(t: f64, period: f64) -> String {
    let h = (crate::time::phase(t, period) / period) as f32 * 300.0;
    format!("hsl({h:.0},85%,45%)")
}

/// The drawing's frame: patch metres to SVG pixels (y up becomes y down).
struct Canvas {
    lo: Vec2,
    hi: Vec2,
}

impl Canvas {
    fn map(&self, p: Vec2) -> (f32, f32) {
        (PAD + (p.x - self.lo.x) * SCALE, PAD + (self.hi.y - p.y) * SCALE)
    }

    /// `points="…"` of a polyline or polygon.
    fn pts(&self, v: &[Vec2]) -> String {
        v.iter()
            .map(|p| {
                let (x, y) = self.map(*p);
                format!("{x:.1},{y:.1}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// Draws `patch` as a standalone SVG document.
#[must_use]
pub fn patch_svg(patch: &Patch, title: &str) -> String {
    let (lo, hi) = patch.polygon.bounds();
    let canvas = Canvas { lo, hi };
    let size = (hi - lo) * SCALE + Vec2::splat(2.0 * PAD);
    let legend_h = 72.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="12">"#,
        w = size.x,
        h = size.y + legend_h
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r##"<polygon points="{}" fill="#f4f1ea" stroke="#333" stroke-width="2"/>"##,
        canvas.pts(patch.polygon.vertices())
    );
    draw_statics(&mut s, &canvas, patch);
    draw_endogenous(&mut s, &canvas, patch);
    draw_trajectories(&mut s, &canvas, patch);
    draw_crossings(&mut s, &canvas, patch);
    draw_legend(&mut s, size.y, patch.period(), title);
    s.push_str("</svg>\n");
    s
}

/// Static obstacles, grey.
fn draw_statics(s: &mut String, canvas: &Canvas, patch: &Patch) {
    for o in &patch.statics {
        match &o.shape {
            Outline::Circle { centre, radius } => {
                let (x, y) = canvas.map(*centre);
                let _ = writeln!(
                    s,
                    r##"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="#888"><title>{}</title></circle>"##,
                    radius * SCALE,
                    o.kind
                );
            }
            Outline::Polygon(v) => {
                let _ = writeln!(
                    s,
                    r##"<polygon points="{}" fill="#999" stroke="#555"><title>{}</title></polygon>"##,
                    canvas.pts(v),
                    o.kind
                );
            }
        }
    }
}

/// Endogenous objects' closed loops, dashed orange, each with its body where it starts.
fn draw_endogenous(s: &mut String, canvas: &Canvas, patch: &Patch) {
    for o in &patch.endogenous {
        let (_, track) = o.closed_track(patch.period());
        let _ = writeln!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#e08000" stroke-width="2" stroke-dasharray="4 3"/>"##,
            canvas.pts(&track)
        );
        let Some(&first) = o.samples.first() else { continue };
        let (x, y) = canvas.map(first);
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="#e08000" fill-opacity="0.35"><title>{}</title></circle>"##,
            o.radius * SCALE,
            o.kind
        );
    }
}

/// Exogenous trajectories, each segment coloured by its phase.
fn draw_trajectories(s: &mut String, canvas: &Canvas, patch: &Patch) {
    for (i, tr) in patch.trajectories.iter().enumerate() {
        let times = tr.times(&patch.grid);
        for (k, w) in tr.points.windows(2).enumerate() {
            let (x0, y0) = canvas.map(w[0]);
            let (x1, y1) = canvas.map(w[1]);
            let _ = writeln!(
                s,
                r#"<line x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y1:.1}" stroke="{}" stroke-width="2" stroke-linecap="round"><title>trajectory {i}</title></line>"#,
                phase_colour(times[k], patch.period())
            );
        }
    }
}

/// Every pattern's crossings: inputs as triangles pointing in, outputs as dots.
fn draw_crossings(s: &mut String, canvas: &Canvas, patch: &Patch) {
    let period = patch.period();
    for (fi, f) in patch.faces.iter().enumerate() {
        let n = f.inward_normal();
        for p in &f.pattern.points {
            let at = f.position(p);
            let (x, y) = canvas.map(at);
            let c = phase_colour(p.t, period);
            let label = format!("face {fi} ({}): t = {:.2} s, {:.2} m/s", f.pattern.id(), p.t, p.speed);
            if f.is_input(p) {
                let tip = canvas.map(at + n * 0.3);
                let side = n.perp() * 0.15;
                let (ax, ay) = canvas.map(at + side);
                let (bx, by) = canvas.map(at - side);
                let _ = writeln!(
                    s,
                    r##"<polygon points="{ax:.1},{ay:.1} {:.1},{:.1} {bx:.1},{by:.1}" fill="{c}" stroke="#000"><title>in, {label}</title></polygon>"##,
                    tip.0, tip.1
                );
            } else {
                let _ = writeln!(
                    s,
                    r##"<circle cx="{x:.1}" cy="{y:.1}" r="6" fill="{c}" stroke="#000"><title>out, {label}</title></circle>"##
                );
            }
        }
    }
}

/// The legend below the drawing (whose height is `top`): the title and the phase colour bar.
fn draw_legend(s: &mut String, top: f32, period: f64, title: &str) {
    let y0 = top + 8.0;
    let _ = writeln!(s, r#"<text x="{PAD}" y="{:.0}">{}</text>"#, y0 + 10.0, escape(title));
    for i in 0..50 {
        let t = period * f64::from(i) / 50.0;
        let _ = writeln!(
            s,
            r#"<rect x="{:.1}" y="{:.0}" width="5" height="12" fill="{}"/>"#,
            PAD + i as f32 * 5.0,
            y0 + 20.0,
            phase_colour(t, period)
        );
    }
    let _ = writeln!(s, r#"<text x="{:.0}" y="{:.0}">phase 0 … π = {period} s</text>"#, PAD + 260.0, y0 + 31.0);
    let _ = writeln!(
        s,
        r#"<text x="{PAD}" y="{:.0}">▲ input  ● output  grey: obstacles  orange: endogenous loops</text>"#,
        y0 + 50.0
    );
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
