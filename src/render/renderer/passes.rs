//! The frame's render passes: the shadow pass (depth from the sun) and the main pass (colour +
//! depth, then the accessories and the overlay), each one instanced draw per slot group with the
//! representation's pipeline, after the statics.

use super::frame::{FrameSettings, FrameStats};
use super::pipelines::{PassPipelines, Pipelines};
use super::static_meshes::StaticMesh;
use super::timing::Timing;
use crate::crowd::frame::AccessoryGroup;
use crate::crowd::frame::{Representation, SlotGroup};
use crate::render::template_gpu::TemplateGpu;

/// What the passes of one frame draw with (borrowed from the renderer after the upload).
pub(super) struct Recorder<'p> {
    pub pipelines: &'p Pipelines,
    pub static_meshes: &'p [StaticMesh],
    pub templates: &'p [TemplateGpu],
    pub groups: &'p [SlotGroup],
    pub accessory_groups: &'p [AccessoryGroup],
    /// Per deformable group, its region of the compute pre-pass's output.
    pub skinned_groups: &'p [wgpu::BindGroup],
    /// The deformable pipelines' palettes (vertex-shader skinning and the accessories).
    pub palette_group: &'p wgpu::BindGroup,
    pub rigid_group: &'p wgpu::BindGroup,
    pub atlas_group: &'p wgpu::BindGroup,
    pub instances: wgpu::BufferSlice<'p>,
    pub overlay_lines: &'p wgpu::Buffer,
    /// Deformable humans were skinned by the compute pre-pass this frame.
    pub compute_mode: bool,
    pub timing: Option<&'p Timing>,
}

impl<'p> Recorder<'p> {
    /// Records the shadow pass into `shadow_view`; returns its draws.
    pub(super) fn shadow_pass(
        &self,
        enc: &mut wgpu::CommandEncoder,
        shadow_view: &wgpu::TextureView,
        frame_shadow: &wgpu::BindGroup,
        settings: &FrameSettings,
    ) -> u32 {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: shadow_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: self.timing.map(|t| wgpu::RenderPassTimestampWrites {
                query_set: &t.queries,
                beginning_of_pass_write_index: Some(2),
                end_of_pass_write_index: Some(3),
            }),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, frame_shadow, &[]);
        self.draw_all(&mut pass, true, settings)
    }

    /// Records the main pass into `colour` / `depth`: the humans and statics, their accessories
    /// (from `accessory_base` in the instance buffer), then the overlay's `lines`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn main_pass(
        &self,
        enc: &mut wgpu::CommandEncoder,
        (colour, depth): (&wgpu::TextureView, &wgpu::TextureView),
        frame_main: &wgpu::BindGroup,
        accessory_base: u32,
        lines: u32,
        settings: &FrameSettings,
        stats: &mut FrameStats,
    ) {
        let clear = wgpu::Color { r: settings.clear[0], g: settings.clear[1], b: settings.clear[2], a: 1.0 };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("main"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: colour,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(clear), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: self.timing.map(|t| wgpu::RenderPassTimestampWrites {
                query_set: &t.queries,
                beginning_of_pass_write_index: Some(4),
                end_of_pass_write_index: Some(5),
            }),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, frame_main, &[]);
        stats.draw_calls =
            self.draw_all(&mut pass, false, settings) + self.draw_accessories(&mut pass, accessory_base, false);
        if lines > 0 {
            pass.set_pipeline(&self.pipelines.overlay);
            pass.set_vertex_buffer(0, self.overlay_lines.slice(..));
            pass.draw(0..2 * lines, 0..1);
            stats.draw_calls += 1;
            stats.overlay_lines = lines;
        }
    }

    /// Records the accessory draws of one pass (deformable pipeline, the wearers' palettes): one
    /// per template × mount worn; returns how many.
    fn draw_accessories(&self, pass: &mut wgpu::RenderPass<'_>, base: u32, shadow: bool) -> u32 {
        let groups = self.accessory_groups;
        if groups.is_empty() {
            return 0;
        }
        let deformable = &self.pipelines.deformable;
        pass.set_pipeline(if shadow { &deformable.shadow } else { &deformable.main });
        pass.set_bind_group(1, self.palette_group, &[]);
        pass.set_vertex_buffer(1, self.instances);
        let mut draws = 0;
        for g in groups {
            let Some(mesh) =
                self.templates.get(usize::from(g.template)).and_then(|t| t.accessories.get(usize::from(g.mount)))
            else {
                continue;
            };
            if mesh.index_count == 0 {
                continue;
            }
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, base + g.start..base + g.start + g.len);
            draws += 1;
        }
        draws
    }

    /// Records the draws of one pass; returns how many.
    fn draw_all(&self, pass: &mut wgpu::RenderPass<'_>, shadow: bool, settings: &FrameSettings) -> u32 {
        let pick = |p: &'p PassPipelines| if shadow { &p.shadow } else { &p.main };
        let instances = self.instances;
        let mut draws = 0;
        if settings.statics {
            pass.set_pipeline(pick(&self.pipelines.statics));
            for mesh in self.static_meshes {
                let count = mesh.count;
                if count == 0 {
                    continue;
                }
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_vertex_buffer(1, mesh.instances.buffer.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mesh.index_count, 0, 0..count);
                draws += 1;
            }
        }
        let mut current: Option<u8> = None;
        let mut deformable_index = 0;
        for g in self.groups {
            let range = g.start..g.start + g.len;
            let t = &self.templates[usize::from(g.template)];
            match g.representation {
                Representation::Deformable(lod) => {
                    let mesh = &t.lods[usize::from(lod).min(t.lods.len() - 1)];
                    if self.compute_mode {
                        if current != Some(1) {
                            pass.set_pipeline(pick(&self.pipelines.rigid));
                            current = Some(1);
                        }
                        // This group's region of the skinned output.
                        pass.set_bind_group(1, &self.skinned_groups[deformable_index], &[]);
                        deformable_index += 1;
                        pass.set_vertex_buffer(0, mesh.uvs.slice(..));
                    } else {
                        if current != Some(0) {
                            pass.set_pipeline(pick(&self.pipelines.deformable));
                            pass.set_bind_group(1, self.palette_group, &[]);
                            current = Some(0);
                        }
                        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    }
                    pass.set_vertex_buffer(1, instances);
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, range);
                }
                Representation::Rigid => {
                    if current != Some(2) {
                        pass.set_pipeline(pick(&self.pipelines.rigid));
                        pass.set_bind_group(1, self.rigid_group, &[]);
                        current = Some(2);
                    }
                    pass.set_vertex_buffer(0, t.rigid_uvs.slice(..));
                    pass.set_vertex_buffer(1, instances);
                    pass.set_index_buffer(t.rigid_indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..t.rigid_index_count, 0, range);
                }
                Representation::Impostor => {
                    if shadow && !settings.impostor_shadows {
                        continue;
                    }
                    if current != Some(3) {
                        pass.set_pipeline(pick(&self.pipelines.impostor));
                        pass.set_bind_group(1, self.atlas_group, &[]);
                        current = Some(3);
                    }
                    pass.set_vertex_buffer(0, instances);
                    pass.draw(0..4, range);
                }
            }
            draws += 1;
        }
        draws
    }
}
