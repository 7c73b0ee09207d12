//! The animator (book 7.3.2, Algorithms 7.2–7.4): walks the LOD selector's slots and fills,
//! per representation, what the renderer uploads:
//!
//! * deformable humans: their skinning palette (quaternion + translation per joint, the book's
//!   two vec4) appended to one joint array, full detail (face, fingers) only at mesh LOD 0;
//! * rigid humans: the pre-deformed keyframe to show;
//! * impostors: the atlas layer of their keyframe, and within each template × appearance slot
//!   they are re-sorted by animation → keyframe (the book's special impostor list).
//!
//! The output is one [`Instance`] per drawn human, in slot order, so every slot group maps to
//! one contiguous instance range and one draw call. Pure and allocation-free once warm.

use super::lod::{Body, Representation, SlotGroup, Slots};
use crate::crowd::assets::MotionKitTable;
use crate::crowd::assets::TemplateAssets;
use crate::crowd::assets::{AnimationCache, Detail, PoseOutput, evaluate};

/// What the GPU gets per drawn human (32 bytes, `#[repr(C)]`, matches the shaders' vertex
/// instance layout).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Instance {
    /// Feet position, metres, relative to the render origin.
    pub position: [f32; 3],
    /// Facing, radians about +Y; 0 faces +Z.
    pub heading: f32,
    /// Deformable: first joint in the joint array. Rigid: the keyframe's first vertex in the
    /// rigid frame buffer. Impostor: atlas layer.
    pub data: u32,
    /// Appearance set, global index ([`AnimationTable::appearance_base`] + the template's own).
    pub appearance: u32,
    /// [`Representation::level`], for the debug colouring.
    pub level: u32,
    /// Template index.
    pub template: u32,
}

/// One joint of a palette as the shaders read it: unit quaternion (x, y, z, w) and translation.
pub type GpuJoint = [f32; 8];

/// Where the uploaded animations sit: per template, the first rigid vertex and impostor layer
/// of each animation (`None`: not uploaded — the scene never asked for it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AnimationTable {
    /// First vertex of each rigid animation's first keyframe in the rigid frame buffer.
    pub rigid_base: Vec<Vec<Option<u32>>>,
    /// Vertices per rigid keyframe, per template.
    pub rigid_vertices: Vec<u32>,
    /// Per template, per impostor animation: the atlas layer of its first keyframe.
    pub impostor_base: Vec<Vec<Option<u32>>>,
    /// First global appearance index of each template.
    pub appearance_base: Vec<u32>,
    /// Per template, per rigid animation: the skeletal clip it was baked from (the accessories
    /// of a rigid human follow that clip's pose at the shown keyframe).
    pub rigid_source: Vec<Vec<Option<u32>>>,
    /// Accessory mounts per template that the renderer has meshes for (bits beyond are ignored).
    pub accessory_mounts: Vec<u8>,
}

/// Accessories of one template and mount, worn by `len` humans: a range of
/// [`Animator::accessory_instances`] whose `data` is the wearer's palette.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AccessoryGroup {
    /// Template index of the wearers.
    pub template: u16,
    /// Mount index in the template's accessory table, below [`MAX_MOUNTS`].
    pub mount: u8,
    /// First instance of the range.
    pub start: u32,
    /// Instances in the range: one per wearer.
    pub len: u32,
}

/// Mounts a template may have (bits of [`crate::crowd::frame::lod::Body::accessories`]).
pub const MAX_MOUNTS: usize = 8;

/// One slot group and what animating it reads.
#[derive(Clone, Copy)]
struct GroupCtx<'a> {
    group: &'a SlotGroup,
    /// The group's bodies (indices into `bodies`), in slot order.
    order: &'a [u32],
    bodies: &'a [Body],
    t: &'a TemplateAssets,
    kits: &'a MotionKitTable,
    table: &'a AnimationTable,
    appearance_base: u32,
}

/// Reused buffers of the animator.
#[derive(Debug)]
pub struct Animator {
    /// Queue the humans' accessories (off: the accessory stage does no work).
    pub accessories: bool,
    caches: Vec<AnimationCache>,
    pose: PoseOutput,
    /// This frame's palettes back to back (each deformable human's, and one per rigid keyframe shown to
    /// accessory wearers); an instance's `data` is where its palette starts.
    pub joints: Vec<GpuJoint>,
    /// One instance per drawn human, in slot order (impostors sorted by atlas layer within their group).
    pub instances: Vec<Instance>,
    /// Accessory instances grouped by (template, mount), and the groups.
    pub accessory_instances: Vec<Instance>,
    /// The ranges of `accessory_instances`, by (template, mount) ascending.
    pub accessory_groups: Vec<AccessoryGroup>,
    accessory_scratch: Vec<(u32, Instance)>,
    accessory_counts: Vec<u32>,
    /// Palettes of rigid keyframes evaluated this frame (cleared, capacity kept).
    keyframe_palettes: std::collections::HashMap<u32, u32>,
    /// Counters of the last frame: deformable palettes evaluated, palettes of rigid keyframes
    /// evaluated for their wearers' accessories, rigid and impostor keyframes picked.
    pub palettes: u32,
    /// Palettes of rigid keyframes evaluated for their wearers' accessories, last frame.
    pub accessory_palettes: u32,
    /// Rigid humans drawn last frame, a keyframe picked for each.
    pub rigid: u32,
    /// Impostors drawn last frame, a keyframe picked for each.
    pub impostors: u32,
    /// Impostor counting sort: instances of the current group with their layer, and a count
    /// per layer.
    impostor_scratch: Vec<Instance>,
    layer_counts: Vec<u32>,
}

impl Default for Animator {
    fn default() -> Self {
        Self::new()
    }
}

impl Animator {
    /// An animator with empty buffers, accessories on.
    #[must_use]
    pub fn new() -> Self {
        Self {
            accessories: true,
            caches: Vec::new(),
            pose: PoseOutput::default(),
            joints: Vec::new(),
            instances: Vec::new(),
            accessory_instances: Vec::new(),
            accessory_groups: Vec::new(),
            accessory_scratch: Vec::new(),
            accessory_counts: Vec::new(),
            keyframe_palettes: std::collections::HashMap::new(),
            palettes: 0,
            accessory_palettes: 0,
            rigid: 0,
            impostors: 0,
            impostor_scratch: Vec::new(),
            layer_counts: Vec::new(),
        }
    }

    /// Animates every human of `slots` at its body's time. Humans whose template, kit or
    /// animation is missing are drawn in the bind posture / first uploaded keyframe rather
    /// than dropped, so a bad kit id is visible but never a panic.
    pub fn animate(
        &mut self,
        slots: &Slots,
        bodies: &[Body],
        templates: &[TemplateAssets],
        kits: &MotionKitTable,
        table: &AnimationTable,
    ) {
        if self.caches.len() != templates.len() {
            self.caches = templates.iter().map(|t| AnimationCache::new(&t.template.skeleton)).collect();
        }
        self.joints.clear();
        self.instances.clear();
        self.accessory_scratch.clear();
        self.keyframe_palettes.clear();
        self.palettes = 0;
        self.accessory_palettes = 0;
        self.rigid = 0;
        self.impostors = 0;
        for group in &slots.groups {
            let range = group.start as usize..(group.start + group.len) as usize;
            let Some(t) = templates.get(usize::from(group.template)) else {
                // Unknown template: emit bind instances so the ranges still line up.
                for &i in &slots.order[range] {
                    self.instances.push(base_instance(&bodies[i as usize], group, 0));
                }
                continue;
            };
            let appearance_base = table.appearance_base.get(usize::from(group.template)).copied().unwrap_or(0);
            let g = GroupCtx { group, order: &slots.order[range], bodies, t, kits, table, appearance_base };
            match group.representation {
                Representation::Deformable(lod) => self.animate_deformable(&g, lod),
                Representation::Rigid => self.animate_rigid(&g),
                Representation::Impostor => self.animate_impostor(&g),
            }
        }
        self.sort_accessories(templates.len());
    }

    /// Deformable humans of one slot group: a palette each (full detail only at LOD 0).
    fn animate_deformable(&mut self, g: &GroupCtx<'_>, lod: u8) {
        let GroupCtx { group, order, bodies, t, kits, table, appearance_base } = *g;
        let detail = if lod == 0 { Detail::Full } else { Detail::Body };
        let cache = &mut self.caches[usize::from(group.template)];
        for &i in order {
            let b = &bodies[i as usize];
            let base = self.joints.len() as u32;
            let clip = kits.get(b.kit).and_then(|k| t.skeletal.get(k.skeletal as usize));
            match clip {
                Some(clip) => {
                    evaluate(&t.template.skeleton, clip, b.time, detail, cache, &mut self.pose);
                    push_palette(&mut self.joints, &self.pose);
                }
                None => self
                    .joints
                    .extend(std::iter::repeat_n([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], t.template.skeleton.len())),
            }
            self.palettes += 1;
            let mut inst = base_instance(b, group, base);
            inst.appearance += appearance_base;
            self.instances.push(inst);
            if self.accessories {
                push_accessories(&mut self.accessory_scratch, table, group.template, b, inst);
            }
        }
    }

    /// Rigid humans of one slot group: the pre-deformed keyframe to show, and a palette per
    /// shown keyframe for the accessories of those who wear any.
    fn animate_rigid(&mut self, g: &GroupCtx<'_>) {
        let GroupCtx { group, order, bodies, t, kits, table, appearance_base } = *g;
        let bases = table.rigid_base.get(usize::from(group.template));
        let verts = table.rigid_vertices.get(usize::from(group.template)).copied().unwrap_or(0);
        for &i in order {
            let b = &bodies[i as usize];
            let kit = kits.get(b.kit);
            let anim = kit.map_or(0, |k| k.rigid as usize);
            let base = bases.and_then(|v| v.get(anim).copied().flatten());
            let frame = match (base, t.rigid.get(anim)) {
                (Some(base), Some(r)) => base + verts * keyframe_slot(phase(b, kit, t), r.frames.len(), true),
                _ => first_uploaded(bases),
            };
            self.rigid += 1;
            let mut inst = base_instance(b, group, frame);
            inst.appearance += appearance_base;
            self.instances.push(inst);
            if self.accessories && worn(table, group.template, b) != 0 {
                // The wearer's pose at the shown keyframe, from the rigid animation's
                // source clip, so the accessory sits where the baked mesh is.
                let source = table
                    .rigid_source
                    .get(usize::from(group.template))
                    .and_then(|v| v.get(anim).copied().flatten())
                    .and_then(|c| t.skeletal.get(c as usize));
                if let (Some(clip), Some(r)) = (source, t.rigid.get(anim)) {
                    // Rigid wearers showing the same keyframe share one palette
                    // (`frame` identifies template, animation and keyframe).
                    let palette_base = match self.keyframe_palettes.get(&frame) {
                        Some(&base) => base,
                        None => {
                            let k = keyframe_slot(phase(b, kit, t), r.frames.len(), true);
                            let time = if r.frequency > 0.0 { k as f32 / r.frequency } else { 0.0 };
                            let cache = &mut self.caches[usize::from(group.template)];
                            evaluate(&t.template.skeleton, clip, time, Detail::Body, cache, &mut self.pose);
                            let base = self.joints.len() as u32;
                            push_palette(&mut self.joints, &self.pose);
                            self.accessory_palettes += 1;
                            self.keyframe_palettes.insert(frame, base);
                            base
                        }
                    };
                    push_accessories(
                        &mut self.accessory_scratch,
                        table,
                        group.template,
                        b,
                        Instance { data: palette_base, ..inst },
                    );
                }
            }
        }
    }

    /// Impostors of one slot group: the atlas layer of their keyframe, sorted by layer.
    fn animate_impostor(&mut self, g: &GroupCtx<'_>) {
        let GroupCtx { group, order, bodies, t, kits, table, appearance_base } = *g;
        let bases = table.impostor_base.get(usize::from(group.template));
        self.impostor_scratch.clear();
        for &i in order {
            let b = &bodies[i as usize];
            let kit = kits.get(b.kit);
            let anim = kit.map_or(0, |k| k.impostor as usize);
            let base = bases.and_then(|v| v.get(anim).copied().flatten());
            let layer = match (base, t.impostor.get(anim)) {
                (Some(base), Some(a)) => base + keyframe_slot(phase(b, kit, t), a.keyframes.len(), false),
                _ => first_uploaded(bases),
            };
            self.impostors += 1;
            let mut inst = base_instance(b, group, layer);
            inst.appearance += appearance_base;
            self.impostor_scratch.push(inst);
        }
        // Layers are allocated animation by animation, keyframe by keyframe, so a
        // stable counting sort by layer gives the book's [animation][keyframe]
        // order within this template × appearance slot.
        counting_sort_by_layer(&self.impostor_scratch, &mut self.layer_counts, &mut self.instances);
    }

    /// Counting sort of the accessory instances by (template, mount) into groups.
    fn sort_accessories(&mut self, templates: usize) {
        let keys = templates.max(1) * MAX_MOUNTS;
        self.accessory_counts.clear();
        self.accessory_counts.resize(keys + 1, 0);
        for &(k, _) in &self.accessory_scratch {
            self.accessory_counts[k as usize + 1] += 1;
        }
        self.accessory_groups.clear();
        for k in 0..keys {
            let (start, len) = (self.accessory_counts[k], self.accessory_counts[k + 1]);
            if len > 0 {
                self.accessory_groups.push(AccessoryGroup {
                    template: (k / MAX_MOUNTS) as u16,
                    mount: (k % MAX_MOUNTS) as u8,
                    start,
                    len,
                });
            }
            self.accessory_counts[k + 1] += start;
        }
        self.accessory_instances.clear();
        self.accessory_instances.resize(self.accessory_scratch.len(), Instance::default());
        for &(k, inst) in &self.accessory_scratch {
            let slot = &mut self.accessory_counts[k as usize];
            self.accessory_instances[*slot as usize] = inst;
            *slot += 1;
        }
    }
}

/// The accessory bits of `b` its template has meshes for.
fn worn(table: &AnimationTable, template: u16, b: &Body) -> u8 {
    let mounts = table.accessory_mounts.get(usize::from(template)).copied().unwrap_or(0).min(MAX_MOUNTS as u8);
    let mask = if mounts >= 8 { u8::MAX } else { (1u8 << mounts) - 1 };
    b.accessories & mask
}

/// Queues one accessory instance per worn mount (`inst.data` = the wearer's palette).
fn push_accessories(
    scratch: &mut Vec<(u32, Instance)>,
    table: &AnimationTable,
    template: u16,
    b: &Body,
    inst: Instance,
) {
    let worn = worn(table, template, b);
    for m in 0..MAX_MOUNTS {
        if worn & (1 << m) != 0 {
            scratch.push((u32::from(template) * MAX_MOUNTS as u32 + m as u32, inst));
        }
    }
}

/// Appends a pose's skinning palette as the GPU reads it (quaternion, translation).
fn push_palette(joints: &mut Vec<GpuJoint>, pose: &PoseOutput) {
    joints.extend(pose.palette.iter().map(|j| {
        let (q, p) = (j.rotation, j.translation);
        [q.x, q.y, q.z, q.w, p.x, p.y, p.z, 0.0]
    }));
}

/// Appends `items` to `out` sorted by `data` (the atlas layer), stable, in O(n + layers).
fn counting_sort_by_layer(items: &[Instance], counts: &mut Vec<u32>, out: &mut Vec<Instance>) {
    let Some(max) = items.iter().map(|i| i.data).max() else { return };
    let layers = max as usize + 1;
    if counts.len() < layers + 1 {
        counts.resize(layers + 1, 0);
    }
    counts[..=layers].iter_mut().for_each(|c| *c = 0);
    for i in items {
        counts[i.data as usize + 1] += 1;
    }
    for k in 0..layers {
        counts[k + 1] += counts[k];
    }
    let base = out.len();
    out.resize(base + items.len(), Instance::default());
    for i in items {
        let slot = &mut counts[i.data as usize];
        out[base + *slot as usize] = *i;
        *slot += 1;
    }
}

fn base_instance(b: &Body, group: &SlotGroup, data: u32) -> Instance {
    Instance {
        position: b.position.to_array(),
        heading: b.heading,
        data,
        appearance: u32::from(group.appearance),
        level: u32::from(group.representation.level()),
        template: u32::from(group.template),
    }
}

fn first_uploaded(bases: Option<&Vec<Option<u32>>>) -> u32 {
    bases.and_then(|v| v.iter().flatten().next().copied()).unwrap_or(0)
}

/// The body's phase in [0, 1) of its kit's skeletal clip (rigid and impostor animations are
/// played in phase with it: they may come from the nearest speed, with another duration).
fn phase(b: &Body, kit: Option<&crate::crowd::assets::MotionKit>, t: &TemplateAssets) -> f32 {
    let span = kit.and_then(|k| t.skeletal.get(k.skeletal as usize)).map_or(1.0, |c| c.span());
    if span > 1e-6 && b.time.is_finite() { (b.time / span).rem_euclid(1.0) } else { 0.0 }
}

/// The nearest of `count` keyframes evenly spread over the cycle; `closing`: the last one
/// repeats the first (rigid frames of a looping clip), so only `count − 1` are distinct.
fn keyframe_slot(phase: f32, count: usize, closing: bool) -> u32 {
    let distinct = if closing && count > 1 { count - 1 } else { count };
    if distinct == 0 {
        return 0;
    }
    ((phase * distinct as f32).round() as usize % distinct) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keyframes_are_the_nearest_in_the_cycle() {
        assert_eq!(keyframe_slot(0.0, 21, true), 0);
        assert_eq!(keyframe_slot(0.999, 21, true), 0, "wraps to the first, not the closing copy");
        assert_eq!(keyframe_slot(0.5, 21, true), 10);
        assert_eq!(keyframe_slot(0.26, 10, false), 3);
        assert_eq!(keyframe_slot(0.3, 0, false), 0);
        assert_eq!(keyframe_slot(0.3, 1, true), 0);
    }

    #[test]
    fn impostors_are_sorted_by_layer_stably() {
        let items: Vec<Instance> = [5u32, 1, 5, 0, 1]
            .iter()
            .enumerate()
            .map(|(k, &l)| Instance { data: l, level: k as u32, ..Instance::default() })
            .collect();
        let (mut counts, mut out) = (Vec::new(), vec![Instance::default()]);
        counting_sort_by_layer(&items, &mut counts, &mut out);
        let got: Vec<(u32, u32)> = out[1..].iter().map(|i| (i.data, i.level)).collect();
        assert_eq!(got, vec![(0, 3), (1, 1), (1, 4), (5, 0), (5, 2)]);
        counting_sort_by_layer(&[], &mut counts, &mut out);
        assert_eq!(out.len(), 6);
    }

    #[test]
    fn instance_layout_is_32_bytes() {
        assert_eq!(std::mem::size_of::<Instance>(), 32);
        assert_eq!(std::mem::size_of::<GpuJoint>(), 32);
    }
}
