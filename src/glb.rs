//! The glTF 2.0 binary container (GLB) and the buffer it carries: what every glTF export of
//! the project (a world's stretch, a human template) writes with. Typed accessors append
//! their values to one binary buffer, each in a 4-byte-aligned buffer view, with the `min` /
//! `max` bounds the specification asks for where it asks for them (positions, animation
//! times).

use std::io::Write;

use glam::{Mat4, Quat, Vec2, Vec3};
use serde_json::{Value, json};

/// `bufferView.target` of vertex attributes.
pub const ARRAY_BUFFER: u32 = 34962;
/// `bufferView.target` of indices.
pub const ELEMENT_ARRAY_BUFFER: u32 = 34963;

const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// The binary buffer of one GLB being assembled, with its buffer views and accessors (their
/// indices are what the glTF document refers to).
#[derive(Default)]
pub struct GlbBuffer {
    /// The binary chunk's bytes.
    pub bin: Vec<u8>,
    /// The document's `bufferViews`.
    pub views: Vec<Value>,
    /// The document's `accessors`.
    pub accessors: Vec<Value>,
}

impl GlbBuffer {
    /// Appends `bytes` as a buffer view (4-byte aligned) and returns its index.
    pub fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    /// An accessor of `count` elements of `kind` ("SCALAR", "VEC3", …) over `bytes`.
    fn accessor(&mut self, bytes: &[u8], component: u32, count: usize, kind: &str, target: Option<u32>) -> usize {
        let view = self.view(bytes, target);
        self.accessors.push(json!({ "bufferView": view, "componentType": component, "count": count, "type": kind }));
        self.accessors.len() - 1
    }

    /// Floats, `N` to an element, with their bounds when `bounded`.
    fn floats<const N: usize>(&mut self, values: &[[f32; N]], kind: &str, target: Option<u32>, bounded: bool) -> usize {
        let bytes: Vec<u8> = values.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        let a = self.accessor(&bytes, FLOAT, values.len(), kind, target);
        if bounded {
            let (mut lo, mut hi) = ([f32::MAX; N], [f32::MIN; N]);
            for v in values {
                for i in 0..N {
                    lo[i] = lo[i].min(v[i]);
                    hi[i] = hi[i].max(v[i]);
                }
            }
            self.accessors[a]["min"] = json!(lo.as_slice());
            self.accessors[a]["max"] = json!(hi.as_slice());
        }
        a
    }

    /// Positions or normals (bounded: the specification requires it of `POSITION`).
    pub fn vec3(&mut self, values: &[Vec3], target: Option<u32>) -> usize {
        let v: Vec<[f32; 3]> = values.iter().map(|v| v.to_array()).collect();
        self.floats(&v, "VEC3", target, true)
    }

    /// Texture coordinates.
    pub fn vec2(&mut self, values: &[Vec2], target: Option<u32>) -> usize {
        let v: Vec<[f32; 2]> = values.iter().map(|v| v.to_array()).collect();
        self.floats(&v, "VEC2", target, false)
    }

    /// Four floats an element (skin weights, colours with alpha).
    pub fn vec4(&mut self, values: &[[f32; 4]], target: Option<u32>) -> usize {
        self.floats(values, "VEC4", target, false)
    }

    /// Rotations as glTF's (x, y, z, w) quaternions.
    pub fn quats(&mut self, values: &[Quat]) -> usize {
        let v: Vec<[f32; 4]> = values.iter().map(|q| q.to_array()).collect();
        self.floats(&v, "VEC4", None, false)
    }

    /// Column-major 4×4 matrices (inverse bind matrices).
    pub fn mat4(&mut self, values: &[Mat4]) -> usize {
        let v: Vec<[f32; 16]> = values.iter().map(Mat4::to_cols_array).collect();
        self.floats(&v, "MAT4", None, false)
    }

    /// Scalars, bounded (the specification requires it of animation times).
    pub fn scalars(&mut self, values: &[f32]) -> usize {
        let v: Vec<[f32; 1]> = values.iter().map(|&v| [v]).collect();
        self.floats(&v, "SCALAR", None, true)
    }

    /// Four unsigned shorts an element (skin joints).
    pub fn u16x4(&mut self, values: &[[u16; 4]], target: Option<u32>) -> usize {
        let bytes: Vec<u8> = values.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, UNSIGNED_SHORT, values.len(), "VEC4", target)
    }

    /// Triangle indices.
    pub fn indices(&mut self, values: &[u32]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, UNSIGNED_INT, values.len(), "SCALAR", Some(ELEMENT_ARRAY_BUFFER))
    }

    /// Completes `doc` with the buffer, its views and accessors, and writes the GLB; returns
    /// its length in bytes.
    ///
    /// # Errors
    /// What `out` reports, or a file over the container's 4 GiB.
    pub fn write<W: Write>(self, mut doc: Value, out: &mut W) -> std::io::Result<usize> {
        let Self { bin, views, accessors } = self;
        doc["buffers"] = json!([{ "byteLength": bin.len() }]);
        doc["bufferViews"] = json!(views);
        doc["accessors"] = json!(accessors);
        write_container(out, &doc, bin)
    }
}

/// Writes the GLB container (header, JSON chunk, binary chunk, each padded to 4 bytes) of
/// `doc` and `bin`; returns its length.
fn write_container<W: Write>(out: &mut W, doc: &Value, mut bin: Vec<u8>) -> std::io::Result<usize> {
    let mut json_bytes = serde_json::to_vec(doc).map_err(std::io::Error::other)?;
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let length = |n: usize| u32::try_from(n).map_err(|_| std::io::Error::other("a GLB is at most 4 GiB"));
    out.write_all(b"glTF")?;
    out.write_all(&2u32.to_le_bytes())?;
    out.write_all(&length(total)?.to_le_bytes())?;
    out.write_all(&length(json_bytes.len())?.to_le_bytes())?;
    out.write_all(b"JSON")?;
    out.write_all(&json_bytes)?;
    out.write_all(&length(bin.len())?.to_le_bytes())?;
    out.write_all(b"BIN\0")?;
    out.write_all(&bin)?;
    out.flush()?;
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_container_is_aligned_and_its_lengths_add_up() {
        let mut b = GlbBuffer::default();
        let p = b.vec3(&[Vec3::new(1.0, -2.0, 3.0), Vec3::new(-1.0, 5.0, 0.5)], Some(ARRAY_BUFFER));
        let j = b.u16x4(&[[0, 1, 2, 3]], None);
        let t = b.scalars(&[0.0, 0.5, 1.0]);
        assert_eq!((p, j, t), (0, 1, 2));
        assert_eq!(b.accessors[0]["min"], json!([-1.0, -2.0, 0.5]));
        assert_eq!(b.accessors[0]["max"], json!([1.0, 5.0, 3.0]));
        assert_eq!(b.accessors[2]["max"], json!([1.0]));
        // The u16 view (8 bytes) starts aligned after the 24 bytes of positions.
        assert_eq!(b.views[1]["byteOffset"], json!(24));
        assert_eq!(b.views[2]["byteOffset"], json!(32));
        let mut out = Vec::new();
        let n = b.write(json!({ "asset": { "version": "2.0" } }), &mut out).unwrap();
        assert_eq!(n, out.len());
        assert_eq!(&out[..4], b"glTF");
        assert_eq!(u32::from_le_bytes(out[8..12].try_into().unwrap()) as usize, out.len());
        let json_len = u32::from_le_bytes(out[12..16].try_into().unwrap()) as usize;
        assert!(json_len.is_multiple_of(4) && out.len().is_multiple_of(4));
        let doc: Value = serde_json::from_slice(&out[20..20 + json_len]).unwrap();
        assert_eq!(doc["buffers"][0]["byteLength"], json!(44));
        assert_eq!(&out[20 + json_len + 4..20 + json_len + 8], b"BIN\0");
    }
}
