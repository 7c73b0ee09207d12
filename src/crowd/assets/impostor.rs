//! Impostor animations (book 7.2.4): what the renderer bakes into texture atlases, one pair per
//! keyframe: a normal map (RGB) and a UV map (RG), each holding the posture seen from every
//! view of a [`ViewLayout`].
//!
//! The default layout is the book's Fig. 7.1 atlas: one 1024 × 1024 texture per keyframe with
//! the UV map in its top half and the normal map in its bottom half, i.e. each map is
//! 1024 × 512 texels: 16 azimuths (every 22.5°) × 4 elevations (0°, 20°, 40°, 60° above the
//! horizon) of 64 × 128-texel cells (a standing human is about twice as tall as wide). The
//! book gives the atlas, not the view count; 16 × 4 is our choice to fill it.
//!
//! Impostors keep fewer keyframes than rigid animations (the book's Table 7.1: 10 Hz against
//! 20 Hz for rigid and 25 Hz for skeletal) and exist for fewer speeds (the motion kits' lists).

use std::f32::consts::TAU;

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Keyframes per second of an impostor animation (book Table 7.1).
pub const IMPOSTOR_FREQUENCY: f32 = 10.0;

/// Bytes per texel of the normal map (RGB8) and of the UV map (RG8).
pub const NORMAL_TEXEL_BYTES: u64 = 3;
pub const UV_TEXEL_BYTES: u64 = 2;

/// The points of view an impostor keyframe is rendered from, and the atlas cell of each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewLayout {
    /// Views around the vertical axis, evenly spaced, the first one in front (+Z).
    pub azimuths: u32,
    /// Elevations of the camera above the horizon, degrees, ascending.
    pub elevations_deg: Vec<f32>,
    /// Texels of one view, width × height.
    pub cell_width: u32,
    /// Texels of one view, height (`cell_width` is its width).
    pub cell_height: u32,
}

impl Default for ViewLayout {
    fn default() -> Self {
        Self { azimuths: 16, elevations_deg: vec![0.0, 20.0, 40.0, 60.0], cell_width: 64, cell_height: 128 }
    }
}

impl ViewLayout {
    /// Number of views: azimuths × elevations.
    #[must_use]
    pub fn views(&self) -> u32 {
        self.azimuths * self.elevations_deg.len() as u32
    }

    /// Size of one map (normal or UV) of one keyframe: azimuths along x, elevations along y.
    #[must_use]
    pub fn atlas_size(&self) -> (u32, u32) {
        (self.azimuths * self.cell_width, self.elevations_deg.len() as u32 * self.cell_height)
    }

    /// Texels of one map; the normal and UV maps of one keyframe hold this many each.
    #[must_use]
    pub fn atlas_texels(&self) -> u64 {
        let (w, h) = self.atlas_size();
        u64::from(w) * u64::from(h)
    }

    /// Bytes of both maps of one keyframe (normal RGB8 + UV RG8), as stored in textures.
    #[must_use]
    pub fn bytes_per_keyframe(&self) -> u64 {
        self.atlas_texels() * (NORMAL_TEXEL_BYTES + UV_TEXEL_BYTES)
    }

    /// Texel rectangle (x, y, width, height) of a view in a map.
    #[must_use]
    pub fn cell_rect(&self, azimuth: u32, elevation: u32) -> (u32, u32, u32, u32) {
        (azimuth * self.cell_width, elevation * self.cell_height, self.cell_width, self.cell_height)
    }

    /// Unit direction from the character to the camera of a view, in the character's space
    /// (Y up, facing +Z; azimuth 0 looks at its face, azimuths turn towards +X).
    #[must_use]
    pub fn view_direction(&self, azimuth: u32, elevation: u32) -> Vec3 {
        let az = if self.azimuths == 0 { 0.0 } else { azimuth as f32 * TAU / self.azimuths as f32 };
        let el = self.elevations_deg.get(elevation as usize).copied().unwrap_or(0.0).to_radians();
        Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos())
    }

    /// The view nearest to `direction` (from the character to the camera, in the character's
    /// space; need not be unit): the nearest azimuth and the nearest elevation. A zero or
    /// non-finite direction gives the front view (0, 0).
    #[must_use]
    pub fn view_for(&self, direction: Vec3) -> (u32, u32) {
        let len = direction.length();
        if !(len.is_finite() && len > 0.0) || self.azimuths == 0 {
            return (0, 0);
        }
        let d = direction / len;
        let horizontal = (d.x * d.x + d.z * d.z).sqrt();
        // Straight above or below: any azimuth is as good; keep the front.
        let azimuth = if horizontal > 1e-6 {
            let az = d.x.atan2(d.z).rem_euclid(TAU);
            let step = TAU / self.azimuths as f32;
            ((az / step).round() as u32) % self.azimuths
        } else {
            0
        };
        let el = d.y.clamp(-1.0, 1.0).asin().to_degrees();
        let elevation = self
            .elevations_deg
            .iter()
            .enumerate()
            .min_by(|(i, a), (j, b)| (*a - el).abs().total_cmp(&(*b - el).abs()).then(i.cmp(j)))
            .map_or(0, |(i, _)| i as u32);
        (azimuth, elevation)
    }
}

/// One impostor animation: which keyframes of its skeletal clip are baked, from which views.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpostorAnimation {
    /// The skeletal clip it is baked from (same name).
    pub clip_name: String,
    /// Keyframes per second actually kept (the clip's duration over the count kept).
    pub frequency: f32,
    /// Indices into the skeletal clip's keyframes, ascending, no repeats.
    pub keyframes: Vec<u32>,
    /// The views each kept keyframe is rendered from.
    pub layout: ViewLayout,
}

impl ImpostorAnimation {
    /// Keeps about `target_frequency` keyframes per second of a skeletal clip of
    /// `clip_keyframes` keyframes over `duration` seconds (at least one), evenly spread.
    #[must_use]
    pub fn from_clip(
        clip_name: &str,
        clip_keyframes: u32,
        duration: f32,
        target_frequency: f32,
        layout: ViewLayout,
    ) -> Self {
        let wanted = if duration.is_finite() && duration > 0.0 && target_frequency.is_finite() && target_frequency > 0.0
        {
            (duration * target_frequency).round().max(1.0) as u32
        } else {
            1
        };
        let n = wanted.min(clip_keyframes.max(1));
        let mut keyframes: Vec<u32> = (0..n)
            .map(|i| {
                let k = (u64::from(i) * u64::from(clip_keyframes) / u64::from(n)) as u32;
                k.min(clip_keyframes.saturating_sub(1))
            })
            .collect();
        keyframes.dedup();
        let frequency = if duration.is_finite() && duration > 0.0 { keyframes.len() as f32 / duration } else { 0.0 };
        Self { clip_name: clip_name.to_owned(), frequency, keyframes, layout }
    }

    /// Bytes of all its atlases (normal RGB + UV RG per keyframe), as the renderer stores them.
    #[must_use]
    pub fn atlas_bytes(&self) -> u64 {
        self.keyframes.len() as u64 * self.layout.bytes_per_keyframe()
    }

    /// The kept keyframe to show at `time` seconds into a looping clip of `duration`.
    #[must_use]
    pub fn keyframe_at(&self, time: f32, duration: f32) -> Option<u32> {
        if self.keyframes.is_empty() {
            return None;
        }
        let n = self.keyframes.len();
        let phase = if duration.is_finite() && duration > 0.0 && time.is_finite() {
            (time / duration).rem_euclid(1.0)
        } else {
            0.0
        };
        let i = ((phase * n as f32) as usize).min(n - 1);
        Some(self.keyframes[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_layout_is_the_books_1024_atlas() {
        let l = ViewLayout::default();
        assert_eq!(l.views(), 64);
        // UV map on top of the normal map: together 1024 × 1024.
        assert_eq!(l.atlas_size(), (1024, 512));
        assert_eq!(l.bytes_per_keyframe(), 1024 * 512 * 5);
        assert_eq!(l.cell_rect(15, 3), (960, 384, 64, 128));
    }

    #[test]
    fn view_selection_picks_the_nearest_view() {
        let l = ViewLayout::default();
        // Every view's own direction selects it, and so does a direction slightly off it.
        for az in 0..l.azimuths {
            for el in 0..l.elevations_deg.len() as u32 {
                let d = l.view_direction(az, el);
                assert_eq!(l.view_for(d), (az, el));
                assert_eq!(l.view_for(d * 7.0 + Vec3::new(0.02, -0.01, 0.03)), (az, el), "{az} {el}");
            }
        }
        // Brute force: the chosen view's direction is (one of) the closest in angle, on random
        // directions above the horizon.
        let mut x = 0x9e37_79b9_u32;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x as f32 / u32::MAX as f32) * 2.0 - 1.0
        };
        for _ in 0..2000 {
            let d = Vec3::new(next(), next().abs() * 0.9, next());
            let (az, el) = l.view_for(d);
            let az_of = |a: u32| a as f32 * TAU / l.azimuths as f32;
            let daz = |a: u32| {
                let t = (d.x.atan2(d.z) - az_of(a)).rem_euclid(TAU);
                t.min(TAU - t)
            };
            let best_az = (0..l.azimuths).map(daz).fold(f32::INFINITY, f32::min);
            assert!(daz(az) <= best_az + 1e-5, "{d} → {az}");
            let e = d.normalize().y.asin().to_degrees();
            let best_el = l.elevations_deg.iter().map(|v| (v - e).abs()).fold(f32::INFINITY, f32::min);
            assert!((l.elevations_deg[el as usize] - e).abs() <= best_el + 1e-4);
        }
        // Behind (−Z) is the view half way round; from the right (+X) a quarter.
        assert_eq!(l.view_for(Vec3::new(0.0, 0.0, -1.0)), (8, 0));
        assert_eq!(l.view_for(Vec3::new(1.0, 0.0, 0.0)), (4, 0));
        assert_eq!(l.view_for(Vec3::new(-1.0, 0.0, 0.0)), (12, 0));
        // Just short of a full turn wraps to the front view.
        assert_eq!(l.view_for(Vec3::new(-0.01, 0.0, 1.0)), (0, 0));
        // Above the highest elevation: the highest; below the horizon: the lowest.
        assert_eq!(l.view_for(Vec3::new(0.0, 10.0, 1.0)).1, 3);
        assert_eq!(l.view_for(Vec3::new(0.0, -1.0, 1.0)).1, 0);
        assert_eq!(l.view_for(Vec3::Y), (0, 3));
        // Degenerate directions never panic.
        assert_eq!(l.view_for(Vec3::ZERO), (0, 0));
        assert_eq!(l.view_for(Vec3::splat(f32::NAN)), (0, 0));
        assert_eq!(ViewLayout::default().view_for(Vec3::new(0.0, 0.0, -1.0)), (8, 0));
    }

    #[test]
    fn keyframes_are_fewer_and_evenly_spread() {
        // A 1.2 s walk at 25 Hz (30 keyframes) keeps 12 at 10 Hz.
        let a = ImpostorAnimation::from_clip("walk_1.0ms", 30, 1.2, IMPOSTOR_FREQUENCY, ViewLayout::default());
        assert_eq!(a.keyframes.len(), 12);
        assert!(a.keyframes.windows(2).all(|w| w[0] < w[1]));
        assert!(*a.keyframes.last().unwrap() < 30);
        assert!((a.frequency - 10.0).abs() < 1e-4);
        assert_eq!(a.atlas_bytes(), 12 * 1024 * 512 * 5);
        assert_eq!(a.keyframe_at(0.0, 1.2), Some(0));
        assert_eq!(a.keyframe_at(1.19, 1.2), a.keyframes.last().copied());
        assert_eq!(a.keyframe_at(1.2 + 0.05, 1.2), Some(0));
        // Never more than the clip has, never none, and bad numbers do not panic.
        assert_eq!(ImpostorAnimation::from_clip("x", 3, 10.0, 10.0, ViewLayout::default()).keyframes, vec![0, 1, 2]);
        let bad = ImpostorAnimation::from_clip("x", 0, f32::NAN, -1.0, ViewLayout::default());
        assert_eq!(bad.keyframes, vec![0]);
        assert_eq!(bad.frequency, 0.0);
        assert_eq!(bad.keyframe_at(f32::NAN, 0.0), Some(0));
    }

    #[test]
    fn serde_round_trip() {
        let a = ImpostorAnimation::from_clip("run_3.0ms", 20, 0.8, IMPOSTOR_FREQUENCY, ViewLayout::default());
        let bytes = postcard::to_stdvec(&a).unwrap();
        let b: ImpostorAnimation = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(a, b);
        assert_eq!(postcard::to_stdvec(&b).unwrap(), bytes);
    }
}
