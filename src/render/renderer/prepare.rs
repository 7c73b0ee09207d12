//! The CPU side of a frame, before anything is recorded: what the LOD selector, the animator and
//! the light-box fit produced, handed to the GPU steps.

use std::time::Instant;

use glam::{Mat4, Vec3};

use super::frame::{FrameSettings, FrameStats};
use crate::crowd::frame::Body;
use crate::render::shadow::{LightBox, fit_light_box};
use crate::render::statics::{Statics, UNIT_MESHES};

/// A frame prepared on the CPU (selected, animated, its jobs planned), ready to upload and
/// record.
pub(super) struct PreparedFrame {
    pub view_proj: Mat4,
    pub light_box: Option<LightBox>,
    /// Deformable humans are skinned by the compute pre-pass this frame.
    pub compute_mode: bool,
    /// Bytes of the pre-pass's output this frame's jobs write.
    pub skinned_bytes: u64,
    /// Selection and animation counters and times; the GPU steps add theirs.
    pub stats: FrameStats,
    /// When the animation ended: the recording time ([`FrameStats::cpu_record`]) counts from
    /// here.
    pub record_start: Instant,
}

/// Shadow box fitted to the drawn humans (book 7.6); none drawn: fitted to the statics near the
/// camera so the ground still gets the objects' shadows.
pub(super) fn frame_light_box(
    settings: &FrameSettings,
    order: &[u32],
    bodies: &[Body],
    statics: &Statics,
) -> Option<LightBox> {
    let to_sun = Vec3::from(settings.lighting.to_sun).normalize_or(Vec3::Y);
    if settings.shadows.enabled {
        let feet = order.iter().map(|&i| bodies[i as usize].position);
        fit_light_box(feet, to_sun, 1.0, 20.0).or_else(|| {
            let near = UNIT_MESHES
                .iter()
                .flat_map(|&s| statics.of(s))
                .map(|i| Vec3::new(i.model[12], 0.0, i.model[14]))
                .filter(|p| (*p - settings.camera.eye).length() < 60.0);
            fit_light_box(near, to_sun, 1.0, 20.0)
        })
    } else {
        None
    }
}
