//! The mesh types a template holds: a skinned body mesh in the bind posture and the
//! segmentation map of region labels in texture space.

use std::collections::HashMap;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::crowd::assets::regions::SKIN;

/// Side of the segmentation map, texels.
pub const SEGMENTATION_SIZE: u32 = 256;

/// A skinned body mesh in the bind posture (model space, metres).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyMesh {
    /// Vertex positions, model space, metres.
    pub positions: Vec<Vec3>,
    /// Unit outward normal per vertex (the distance field's gradient).
    pub normals: Vec<Vec3>,
    /// Texture coordinates per vertex in [0, 1]², one chart per body part; seam vertices are split.
    pub uvs: Vec<Vec2>,
    /// Up to four joint influences per vertex; unused slots have weight 0 (joint 0).
    pub joints: Vec<[u16; 4]>,
    /// Sum to 1.
    pub weights: Vec<[f32; 4]>,
    /// Region label per vertex (SKIN, HAIR, TOP, BOTTOM, SHOES).
    pub regions: Vec<u8>,
    /// Triangles, three vertex indices each, counter-clockwise seen from outside.
    pub indices: Vec<u32>,
}

impl BodyMesh {
    /// Number of triangles.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Axis-aligned bounds (min, max); zeros when empty.
    #[must_use]
    pub fn bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        let lo = self.positions.iter().fold(Vec3::splat(f32::MAX), |a, &p| a.min(p));
        let hi = self.positions.iter().fold(Vec3::splat(f32::MIN), |a, &p| a.max(p));
        (lo, hi)
    }

    /// Why the surface is not closed and consistently oriented, if it is not. Vertices split
    /// along UV seams share a position, so edges are compared between welded positions.
    #[must_use]
    pub fn topology_error(&self) -> Option<String> {
        let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
        let ids: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                let n = weld.len() as u32;
                *weld.entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).or_insert(n)
            })
            .collect();
        // Directed edge → count; a closed, oriented surface has each directed edge once and its
        // reverse once.
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for t in self.indices.chunks_exact(3) {
            let v = [ids[t[0] as usize], ids[t[1] as usize], ids[t[2] as usize]];
            if v[0] == v[1] || v[1] == v[2] || v[0] == v[2] {
                return Some(format!("degenerate triangle {v:?}"));
            }
            for k in 0..3 {
                *directed.entry((v[k], v[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &n) in &directed {
            if n != 1 {
                return Some(format!("directed edge {a}->{b} used {n} times (orientation or non-manifold)"));
            }
            if !directed.contains_key(&(b, a)) {
                return Some(format!("edge {a}-{b} has one triangle (hole)"));
            }
        }
        None
    }
}

/// Region labels in texture space (R8), row-major, row 0 at v = 0.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SegmentationMap {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// `width × height` region labels, row-major.
    pub labels: Vec<u8>,
}

impl SegmentationMap {
    /// Nearest texel's label at `uv` (clamped to the map).
    #[must_use]
    pub fn label_at(&self, uv: Vec2) -> u8 {
        if self.width == 0 || self.height == 0 || self.labels.is_empty() {
            return SKIN;
        }
        let x = ((uv.x.clamp(0.0, 1.0) * self.width as f32) as u32).min(self.width - 1);
        let y = ((uv.y.clamp(0.0, 1.0) * self.height as f32) as u32).min(self.height - 1);
        self.labels.get((y * self.width + x) as usize).copied().unwrap_or(SKIN)
    }
}
