//! The book's per-frame pipeline as one piece (Fig. 7.4): the LOD selector sorts the frame's
//! bodies into slots, then the animator turns the slots into instances and palettes. The
//! renderer owns one conductor and consumes what it leaves behind; it never selects or
//! animates by itself, so every caller of the stages runs them in the same order.

use std::time::Instant;

use super::animator::{AnimationTable, Animator};
use super::lod::{Body, LodConfig, LodSelector, PatchCell, Slots, View};
use crate::crowd::assets::MotionKitTable;
use crate::crowd::assets::TemplateAssets;

/// The CPU stages of a frame and their reused buffers (allocation-free once warm).
pub struct FrameConductor {
    selector: LodSelector,
    /// The bodies drawn this frame, grouped (template, level, appearance); read by the passes.
    pub slots: Slots,
    /// The instances and palettes of this frame's slots; read by the upload.
    pub animator: Animator,
}

/// What one run of the stages did: wall times in seconds (the counters are in the conductor's
/// `slots` and `animator`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    pub select: f64,
    pub animate: f64,
}

/// What the stages read in one frame.
#[derive(Clone, Copy)]
pub struct StageInput<'a> {
    /// LOD and LOS thresholds; they should pass [`LodConfig::validate`].
    pub lod: &'a LodConfig,
    /// The camera.
    pub view: &'a View,
    /// The patches' bounding spheres and body ranges.
    pub cells: &'a [PatchCell],
    /// This frame's body entities; a body's index is its identity for the LOD hysteresis.
    pub bodies: &'a [Body],
    /// The human templates with their animations, by template index.
    pub templates: &'a [TemplateAssets],
    /// The motion kits the bodies' `kit` ids refer to.
    pub kits: &'a MotionKitTable,
    /// Where the renderer uploaded each template's rigid and impostor animations.
    pub table: &'a AnimationTable,
    /// Draw the accessories people wear.
    pub accessories: bool,
}

impl Default for FrameConductor {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameConductor {
    /// A conductor with empty buffers.
    #[must_use]
    pub fn new() -> Self {
        Self { selector: LodSelector::new(), slots: Slots::default(), animator: Animator::new() }
    }

    /// Forgets the LOD hysteresis (the next frame selects from scratch), e.g. after a camera
    /// jump.
    pub fn reset_lod(&mut self) {
        self.selector.reset();
    }

    /// Runs LOD selection, then animation, on one frame's bodies.
    pub fn run(&mut self, input: &StageInput<'_>) -> StageTimes {
        let t0 = Instant::now();
        let appearances = input.templates.iter().map(|t| t.template.appearances.len()).max().unwrap_or(1);
        self.selector.select(
            input.lod,
            input.view,
            input.cells,
            input.bodies,
            input.templates.len(),
            appearances,
            &mut self.slots,
        );
        let t1 = Instant::now();
        self.animator.accessories = input.accessories;
        self.animator.animate(&self.slots, input.bodies, input.templates, input.kits, input.table);
        let t2 = Instant::now();
        StageTimes { select: (t1 - t0).as_secs_f64(), animate: (t2 - t1).as_secs_f64() }
    }
}
