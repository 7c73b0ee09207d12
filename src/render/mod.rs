//! The GPU side (feature `render`): the three-LOD crowd renderer with shadows on wgpu.
//!
//! Layering: `context` (adapter, device) → `target` (offscreen, readback) → `humans` (templates
//! on the GPU, impostor bake) + `statics` (ground, objects) → `shadow` (the book's light box) →
//! `renderer` (per frame: the crowd's `FrameConductor` — LOD selector → animator — then upload →
//! shadow pass → main pass). `scene`
//! reads scene files; `metrics` compares images (PSNR, silhouette IoU); `report` measures
//! accuracy against time. The pure stages (LOD selection, animation) live in `crowd`.
//!
//! * **GPU data** (`humans`). Per template: each mesh LOD (vertex buffer with joints and
//!   weights, index buffer, a UV-only buffer and a storage copy for the compute pre-pass), the
//!   rigid LOD's UVs and indices (shared by its keyframes), appearance sets (storage), the
//!   segmentation map (one layer of an `R8Uint` array per template), and — only for the kits a
//!   scene uses — every rigid keyframe in one storage buffer and the impostor atlases.
//! * **Impostor bake**: each kept keyframe is skinned on the CPU (LOD 0) and drawn orthographically
//!   into one layer of two `Rgba8Unorm` atlas arrays, all views of the layout per layer (one
//!   viewport per view): character-space normals in RGB and body UVs in RG, alpha = coverage. At
//!   run time the quad is the plane perpendicular to the nearest baked view (picked in the vertex
//!   shader exactly as `ViewLayout::view_for`), texels are fetched nearest (filtering would mix
//!   normals across the silhouette), shaded with the rotated normal and coloured through the UV →
//!   segmentation → appearance path of the meshes, so an impostor keeps its person's clothes.
//! * **One shading rule**: all three representations share `human_albedo` + `lighting` (WGSL in
//!   `shaders/common.wgsl`): the book's three directional lights (the sun with shadows, two fills)
//!   and ambient. A human changes representation, not colour.
//! * **Shadows** (`shadow`): the light box is computed with the book's four steps from
//!   the drawn humans' feet (2 m tall), widened by 1 m and extended 20 m towards the sun for taller
//!   static casters; tested to contain every drawn human head to foot. Shadow pass: depth only,
//!   no culling, hardware slope bias; deformable, rigid and (beyond the book) impostors cast — an
//!   impostor casts the quad of the view nearest the sun, alpha-tested. Receivers sample with PCF
//!   over 1–16 taps of a Poisson disk rotated per pixel by a hash of the pixel (stochastic, but
//!   deterministic frame to frame).
//! * **Accessories** (hat, glasses, backpack; `Body::accessories` bits over the template's
//!   mounts): each mount's mesh is put into the bind pose's model space (joint bind transform ×
//!   the template's offset) and bound to its joint with weight 1, so the deformable pipeline
//!   draws it with the wearer's palette — exactly rigid on that joint. Rigid wearers get the
//!   palette of the keyframe they show (evaluated from the rigid animation's source clip, shared
//!   by all wearers of that keyframe). One draw per template × mount worn. Impostors do not carry
//!   accessories (they would need one bake per combination).
//! * **Draws**: one `draw_indexed` per slot group (deformable: the LOD mesh; rigid: the rigid
//!   LOD's indices, positions pulled from the keyframe storage by `instance.data + vertex_index`;
//!   impostor: a 4-vertex strip), in both passes, plus one per static shape. Draw calls grow with
//!   groups (≤ templates × 6 × appearances), not with humans (tested: 40 and 400 humans, 1 draw).
//! * **Skinning** in the vertex shader (default) or in a compute pre-pass (`--compute-skinning`)
//!   whose output the rigid pipeline draws; both use the same WGSL `skin()`, tested against the
//!   CPU reference (≤ 1e-4) and against each other (PSNR ≥ 40 dB).
//! * **Only what the frame calls for**: no shadow pass without shadows or without anything to
//!   fit the box to, no compute pass without deformable humans, no draw for an empty group or
//!   shape, no upload or bake of an animation no kit in the scene uses; `FrameStats` counts draws,
//!   dispatches and humans per level.
//! * **Colour**: offscreen targets are `Rgba8UnormSrgb`, shaders write linear colour. The window
//!   renders into the same kind of target and `render::present` copies it onto the surface through
//!   an sRGB view of the (plain `Bgra8Unorm`) surface texture; egui draws on the plain view, as
//!   egui-wgpu expects. So the window shows exactly what tests read back, and F12 saves that frame.

mod atlas_cache;
mod context;
mod effects;
mod gpu;
mod headless;
mod humans;
mod impostor_bake;
mod metrics;
mod overlay;
mod present;
mod renderer;
mod report;
mod scene;
mod shadow;
mod statics;
mod target;
mod template_gpu;

// The face: what the rest of the crate and its users reach.
pub use self::atlas_cache::{AtlasCache, AtlasCacheUse, AtlasSize, bake_key, is_atlas_cache};
pub use self::context::{RenderContext, RenderError};
pub use self::effects::{Effects, EffectsError, Overlays, Tiers};
pub use self::headless::{Headless, PreparedScene};
pub use self::humans::{BakeOptions, CrowdAssetsGpu, UploadStats};
pub use self::metrics::{iou, mask_not, psnr};
pub use self::overlay::Overlay;
pub use self::present::Presenter;
pub use self::renderer::{Camera, CrowdRenderer, FrameInput, FrameSettings, FrameStats, PassTimes, Skinning, Uploads};
pub use self::report::{
    Displayable, MEDIAN_MIN_FRAMES, RenderReport, RenderReportOptions, RenderRow, ShadowRow, SkinningRow, Statistic,
    attach_storage, render_markdown, render_panels, run_render_report,
};
pub use self::scene::{SCENE_CELL_SIZE, SceneDesc, SceneError, ShadowDesc, TemplateRef, bin_cells};
pub use self::statics::{Material, PolyMesh, StaticInstance, Statics};
pub use self::target::OffscreenTarget;
