//! GPU timestamps of the passes: six queries (begin and end of skinning, shadow and main),
//! resolved into a buffer and read back after the frame's submit.

use super::frame::PassTimes;
use crate::render::context::{RenderContext, RenderError};
use crate::render::target::map_read;

pub(super) struct Timing {
    pub queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    period_ns: f64,
}

impl Timing {
    pub(super) fn new(ctx: &RenderContext) -> Self {
        let queries = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: 6,
        });
        let buffer = |usage| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamps"),
                size: 48,
                usage,
                mapped_at_creation: false,
            })
        };
        Self {
            queries,
            resolve: buffer(wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            read: buffer(wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ),
            period_ns: f64::from(ctx.queue.get_timestamp_period()),
        }
    }

    /// Records the copy of the six timestamps into the readable buffer (last, before submit).
    pub(super) fn resolve(&self, enc: &mut wgpu::CommandEncoder) {
        enc.resolve_query_set(&self.queries, 0..6, &self.resolve, 0);
        enc.copy_buffer_to_buffer(&self.resolve, 0, &self.read, 0, 48);
    }

    /// Reads the submitted frame's timestamps: each recorded pass's time (skinning, shadow,
    /// main), milliseconds.
    pub(super) fn read(&self, ctx: &RenderContext, recorded: [bool; 3]) -> Result<PassTimes, RenderError> {
        let bytes = map_read(ctx, &self.read)?;
        let ts: Vec<u64> = bytes.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
        let ms = |i: usize| recorded[i].then(|| ts[2 * i + 1].saturating_sub(ts[2 * i]) as f64 * self.period_ns * 1e-6);
        Ok(PassTimes { skinning: ms(0), shadow: ms(1), main: ms(2) })
    }
}
