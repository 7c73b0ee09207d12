//! The compute skinning pre-pass: per frame, one job per deformable human (its palette, its
//! region of the output, its vertex count) and one dispatch per deformable group; the draw passes
//! then read the skinned vertices like rigid keyframes.

use bytemuck::{Pod, Zeroable};

use super::bindings::storage_entry;
use super::frame::FrameStats;
use super::timing::Timing;
use crate::crowd::frame::Instance;
use crate::crowd::frame::{Representation, SlotGroup};
use crate::render::context::{RenderContext, RenderError};
use crate::render::gpu::{self, GrowBuffer};
use crate::render::target::map_read;
use crate::render::template_gpu::TemplateGpu;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct SkinJob {
    palette_base: u32,
    output_base: u32,
    vertex_count: u32,
    pad: u32,
}

/// Jobs per 256 bytes, the storage-buffer offset alignment WebGPU guarantees.
const JOBS_PER_ALIGNMENT: usize = 16;

/// The pre-pass's pipeline, buffers and this frame's jobs.
pub(super) struct ComputeSkinning {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    jobs: GrowBuffer,
    output: GrowBuffer,
    job_data: Vec<SkinJob>,
    /// First job of each deformable group.
    group_jobs: Vec<u32>,
    /// Per deformable group: its (offset, size) in the output, and the draw passes' bind group
    /// of that region.
    regions: Vec<(u64, u64)>,
    pub draw_groups: Vec<wgpu::BindGroup>,
}

impl ComputeSkinning {
    pub(super) fn new(device: &wgpu::Device) -> Self {
        let module =
            gpu::shader(device, "compute skinning", &[gpu::SKIN_WGSL, include_str!("../shaders/skin_compute.wgsl")]);
        let cs = wgpu::ShaderStages::COMPUTE;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("compute skinning"),
            entries: &[
                storage_entry(0, cs),
                storage_entry(1, cs),
                storage_entry(2, cs),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: cs,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: false },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("compute skinning"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("compute skinning"),
            layout: Some(&pl),
            module: &module,
            entry_point: Some("cs_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self {
            pipeline,
            layout,
            jobs: GrowBuffer::new(device, "skin jobs", wgpu::BufferUsages::STORAGE, 4096),
            output: GrowBuffer::new(
                device,
                "skinned vertices",
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                1 << 20,
            ),
            job_data: Vec::new(),
            group_jobs: Vec::new(),
            regions: Vec::new(),
            draw_groups: Vec::new(),
        }
    }

    /// Grows the output to `bytes` and makes one draw bind group per group region.
    pub(super) fn ensure_output(&mut self, device: &wgpu::Device, bytes: u64, storage_layout: &wgpu::BindGroupLayout) {
        if bytes > self.output.buffer.size() {
            let limit = device.limits().max_buffer_size;
            self.output.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("skinned vertices"),
                size: bytes.checked_next_power_of_two().filter(|&b| b <= limit).unwrap_or(bytes),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        self.draw_groups.clear();
        for &region in &self.regions {
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("skinned vertices"),
                layout: storage_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: self.region(region) }],
            });
            self.draw_groups.push(group);
        }
    }

    pub(super) fn region(&self, (offset, size): (u64, u64)) -> wgpu::BindingResource<'_> {
        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: &self.output.buffer,
            offset,
            size: std::num::NonZeroU64::new(size),
        })
    }

    /// Bytes the pre-pass would store for this frame's deformable groups (each region aligned
    /// to 256 bytes).
    pub(super) fn needed_bytes(groups: &[SlotGroup], templates: &[TemplateGpu]) -> u64 {
        groups
            .iter()
            .filter_map(|g| match g.representation {
                Representation::Deformable(lod) => {
                    let t = &templates[usize::from(g.template)];
                    let v = t.lods[usize::from(lod).min(t.lods.len() - 1)].vertex_count;
                    Some((u64::from(v) * u64::from(g.len) * 32).next_multiple_of(256))
                }
                _ => None,
            })
            .sum()
    }

    /// Builds the frame's jobs and output regions and rewrites the deformable instances to point
    /// at their output; returns the output's size in bytes (for [`Self::ensure_output`]).
    pub(super) fn plan(&mut self, groups: &[SlotGroup], instances: &mut [Instance], templates: &[TemplateGpu]) -> u64 {
        self.job_data.clear();
        self.group_jobs.clear();
        self.regions.clear();
        // Each group writes its own region of the output, bound alone (a whole crowd's
        // vertices may exceed the storage binding limit; one group does not).
        let mut region_start = 0u64;
        for g in groups {
            if let Representation::Deformable(lod) = g.representation {
                // Each group's jobs start at a 256-byte boundary (storage offset alignment).
                while !self.job_data.len().is_multiple_of(JOBS_PER_ALIGNMENT) {
                    self.job_data.push(SkinJob::zeroed());
                }
                self.group_jobs.push(self.job_data.len() as u32);
                let t = &templates[usize::from(g.template)];
                let mesh = &t.lods[usize::from(lod).min(t.lods.len() - 1)];
                let mut out_base = 0u32;
                for inst in &mut instances[g.start as usize..(g.start + g.len) as usize] {
                    self.job_data.push(SkinJob {
                        palette_base: inst.data,
                        output_base: out_base,
                        vertex_count: mesh.vertex_count,
                        pad: 0,
                    });
                    inst.data = out_base;
                    out_base += mesh.vertex_count;
                }
                let bytes = (u64::from(out_base) * 32).max(32);
                self.regions.push((region_start, bytes));
                region_start = (region_start + bytes).next_multiple_of(256);
            }
        }
        region_start
    }

    /// Uploads the jobs and records the pre-pass: one dispatch per deformable group (each group
    /// has one mesh); jobs are contiguous per group.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn record(
        &mut self,
        ctx: &RenderContext,
        enc: &mut wgpu::CommandEncoder,
        timing: Option<&Timing>,
        palette: &wgpu::Buffer,
        groups: &[SlotGroup],
        templates: &[TemplateGpu],
        stats: &mut FrameStats,
    ) {
        let device = &ctx.device;
        self.jobs.write(device, &ctx.queue, bytemuck::cast_slice(&self.job_data));
        stats.uploads.skin_jobs = std::mem::size_of_val(self.job_data.as_slice()) as u64;
        let max_vertices = self.job_data.iter().map(|j| j.vertex_count).max().unwrap_or(0);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("skinning"),
            timestamp_writes: timing.map(|t| wgpu::ComputePassTimestampWrites {
                query_set: &t.queries,
                beginning_of_pass_write_index: Some(0),
                end_of_pass_write_index: Some(1),
            }),
        });
        pass.set_pipeline(&self.pipeline);
        // One dispatch per group (each group has one mesh); jobs are contiguous per group.
        for ((g, &job), &region) in groups
            .iter()
            .filter(|g| matches!(g.representation, Representation::Deformable(_)))
            .zip(&self.group_jobs)
            .zip(&self.regions)
        {
            let Representation::Deformable(lod) = g.representation else { continue };
            let t = &templates[usize::from(g.template)];
            let mesh = &t.lods[usize::from(lod).min(t.lods.len() - 1)];
            let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("compute skinning"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: palette.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: mesh.storage.as_entire_binding() },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                            buffer: &self.jobs.buffer,
                            offset: u64::from(job) * 16,
                            size: None,
                        }),
                    },
                    wgpu::BindGroupEntry { binding: 3, resource: self.region(region) },
                ],
            });
            pass.set_bind_group(0, &bg, &[]);
            pass.dispatch_workgroups(max_vertices.div_ceil(64).max(1), g.len, 1);
            stats.compute_dispatches += 1;
        }
    }

    /// The output of the last frame (positions and normals per vertex, two vec4 each), read
    /// back.
    pub(super) fn read_back(&self, ctx: &RenderContext, vertices: u32) -> Result<Vec<[f32; 8]>, RenderError> {
        let bytes = u64::from(vertices) * 32;
        let read = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("skinned readback"),
            size: bytes.max(32),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.output.buffer, 0, &read, 0, bytes.min(self.output.buffer.size()));
        ctx.queue.submit([enc.finish()]);
        let data = map_read(ctx, &read)?;
        Ok(bytemuck::cast_slice::<u8, [f32; 8]>(&data[..bytes as usize]).to_vec())
    }
}
