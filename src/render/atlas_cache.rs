//! The impostor atlases of one bake, kept in a file so that the next run uploads them instead
//! of rendering every keyframe again (the bake is most of a window's start on a software
//! rasteriser: about 30 s of lavapipe for the street's kits).
//!
//! A file holds one bake, named by the hash of everything that bake reads (its *key*): the
//! templates' meshes, skeletons and the clips baked, the keyframe list, the view layout, the
//! atlas format, the bake shader, the adapter that rendered it and the caller's build
//! identity. It is never trusted: a file whose header, key, sizes or checksum (CRC-32 of its
//! payload) disagree with the bake asked for is ignored and written again; a file is written
//! next to its name and renamed into place, so a killed run leaves no half-written cache.
//!
//! Layout (little-endian): `CPATLAS2`, key `u64`, width, height, layers (`u32` each), then one
//! block per layer of each atlas (every normal-atlas layer, then every UV-atlas layer): its
//! compressed length and the CRC-32 of its texels (`u32` each), and the texels (rows tightly
//! packed, 4 bytes a texel) compressed with LZ4 — mostly transparent, they shrink ~6×, and
//! LZ4 decodes at memory speed, which is what a warm start waits for.

use std::io::Read;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

const MAGIC: &[u8; 8] = b"CPATLAS2";
const HEADER: usize = 8 + 8 + 3 * 4;
/// Cache files a folder keeps (one per bake: the street's kits, a city's, a scene's).
const KEPT: usize = 4;
/// Layers decoded together (in parallel) and handed to the caller as one upload.
const BATCH: usize = 32;

/// Where a renderer keeps its baked impostor atlases between runs: a folder of one file per
/// bake, of which the four newest are kept.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AtlasCache {
    /// The folder of the cache files (one file per bake; it is created when missing).
    pub folder: PathBuf,
    /// Names the build that bakes (the binary's hash, say): a file of another build is
    /// baked again, so a change to the bake's code never shows an old atlas.
    pub build: String,
}

/// The sizes of one bake: `layers` keyframes of two `width` × `height` RGBA8 atlases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtlasSize {
    /// Width of a layer in texels (the layout's azimuths × its view cell width).
    pub width: u32,
    /// Height of a layer in texels (its elevations × the view cell height).
    pub height: u32,
    /// Layers of each atlas: one per baked impostor keyframe.
    pub layers: u32,
}

impl AtlasSize {
    /// Bytes of one atlas's every layer (4 a texel).
    #[must_use]
    pub fn atlas_bytes(self) -> usize {
        4 * self.width as usize * self.height as usize * self.layers as usize
    }
}

/// What became of the cache in one upload (for the report).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum AtlasCacheUse {
    /// No cache asked for: baked.
    #[default]
    Off,
    /// Read from this file: nothing baked.
    Read(PathBuf),
    /// Baked and written to this file; `why` says why the file was not read (missing,
    /// another bake's, damaged).
    Written {
        /// The cache file written.
        path: PathBuf,
        /// Why the file could not be read first (e.g. "not baked yet").
        why: String,
    },
    /// Baked, but the file could not be written (the next run bakes again).
    NotWritten {
        /// The cache file that should have been written.
        path: PathBuf,
        /// Why reading back the bake or writing the file failed.
        why: String,
    },
}

impl AtlasCache {
    /// The file of the bake `key`.
    #[must_use]
    pub fn path(&self, key: u64) -> PathBuf {
        self.folder.join(format!("impostors-{key:016x}.atlas"))
    }

    /// Reads bake `key` from its file ([`AtlasCache::path`]) and hands it to `upload` batch by batch, in file order: (atlas 0 for
    /// normals or 1 for UVs, the batch's first layer, its layers' texels). A batch is handed
    /// over only once its checksums hold; the file is whole only when this returns `Ok` (on an
    /// error the caller bakes over what it was handed).
    ///
    /// # Errors
    /// A few words on why the file is not used: none yet, another bake's, damaged.
    pub fn read(
        &self,
        key: u64,
        size: AtlasSize,
        mut upload: impl FnMut(usize, u32, &[u8]),
    ) -> Result<PathBuf, String> {
        let path = self.path(key);
        let bytes = std::fs::read(&path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => "not baked yet".to_owned(),
            _ => format!("the file cannot be read ({e})"),
        })?;
        let fail = |why: String| format!("the file {why}");
        if size.atlas_bytes() == 0 {
            return Err(fail("cannot hold an empty bake".into()));
        }
        let blocks = blocks(&bytes, key, size).map_err(fail)?;
        let layer = size.atlas_bytes() / size.layers.max(1) as usize;
        let per_atlas = size.layers as usize;
        let mut texels = Vec::new();
        for atlas in 0..2 {
            for first in (0..per_atlas).step_by(BATCH) {
                let batch = &blocks[atlas * per_atlas + first..atlas * per_atlas + (first + BATCH).min(per_atlas)];
                texels.resize(batch.len() * layer, 0);
                texels.par_chunks_mut(layer).zip(batch).try_for_each(|(out, &(packed, crc))| {
                    match lz4_flex::block::decompress_into(packed, out) {
                        Ok(n) if n == layer && crc32fast::hash(out) == crc => Ok(()),
                        Ok(_) => Err(fail(format!("is damaged (layer {} of atlas {atlas})", first + 1))),
                        Err(e) => Err(fail(format!("is damaged ({e})"))),
                    }
                })?;
                upload(atlas, first as u32, &texels);
            }
        }
        Ok(path)
    }

    /// Writes the atlases of bake `key` atomically (`normal` and `uv` hold every layer in
    /// order); returns the file.
    ///
    /// # Errors
    /// A line naming the file and what failed (a missing permission, a full disk).
    pub fn write(&self, key: u64, size: AtlasSize, normal: &[u8], uv: &[u8]) -> Result<PathBuf, String> {
        let path = self.path(key);
        let fail = |e: &dyn std::fmt::Display| format!("{} cannot be written ({e})", path.display());
        if normal.len() != size.atlas_bytes() || uv.len() != size.atlas_bytes() {
            return Err(fail(&"the atlases do not have the size given"));
        }
        std::fs::create_dir_all(&self.folder).map_err(|e| fail(&e))?;
        crate::output::write_atomic(&path, &encode(key, size, normal, uv)).map_err(|e| fail(&e))?;
        self.prune(&path);
        Ok(path)
    }

    /// Removes all but the [`KEPT`] newest cache files of the folder (every build bakes anew,
    /// so old bakes would pile up); `just_written` always stays. Only files the cache wrote
    /// are touched, and a file that cannot be removed is left.
    fn prune(&self, just_written: &Path) {
        let Ok(entries) = std::fs::read_dir(&self.folder) else { return };
        let mut files: Vec<(std::time::SystemTime, PathBuf)> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p != just_written && p.extension().is_some_and(|x| x == "atlas") && is_atlas_cache(p))
            .filter_map(|p| Some((std::fs::metadata(&p).ok()?.modified().ok()?, p)))
            .collect();
        files.sort_by_key(|f| std::cmp::Reverse(f.0));
        for (_, old) in files.iter().skip(KEPT - 1) {
            let _ = std::fs::remove_file(old);
        }
    }
}

fn encode(key: u64, size: AtlasSize, normal: &[u8], uv: &[u8]) -> Vec<u8> {
    let layer = (size.atlas_bytes() / size.layers.max(1) as usize).max(1);
    let packed: Vec<(u32, Vec<u8>)> = normal
        .par_chunks(layer)
        .chain(uv.par_chunks(layer))
        .map(|texels| (crc32fast::hash(texels), lz4_flex::block::compress(texels)))
        .collect();
    let mut out = Vec::with_capacity(HEADER + packed.iter().map(|(_, p)| 8 + p.len()).sum::<usize>());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&key.to_le_bytes());
    for v in [size.width, size.height, size.layers] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for (crc, p) in &packed {
        out.extend_from_slice(&(p.len() as u32).to_le_bytes());
        out.extend_from_slice(&crc.to_le_bytes());
        out.extend_from_slice(p);
    }
    out
}

/// The file's blocks (compressed texels, CRC) once its header says it holds bake `key` of
/// `size` and the blocks fill the file exactly.
fn blocks(bytes: &[u8], key: u64, size: AtlasSize) -> Result<Vec<(&[u8], u32)>, String> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err("is not an impostor atlas cache of this version".into());
    }
    let word = |at: usize| bytes.get(at..at + 4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]));
    if bytes[8..16] != key.to_le_bytes() {
        return Err("holds another bake".into());
    }
    let stored =
        AtlasSize { width: word(16).unwrap_or(0), height: word(20).unwrap_or(0), layers: word(24).unwrap_or(0) };
    if stored != size {
        return Err(format!("holds atlases of another size ({stored:?})"));
    }
    let mut at = HEADER;
    let mut out = Vec::with_capacity(2 * size.layers as usize);
    for _ in 0..2 * size.layers {
        let (Some(len), Some(crc)) = (word(at), word(at + 4)) else { return Err("is damaged (cut short)".into()) };
        let packed = bytes.get(at + 8..at + 8 + len as usize).ok_or("is damaged (cut short)")?;
        out.push((packed, crc));
        at += 8 + len as usize;
    }
    if at != bytes.len() {
        return Err("is damaged (bytes after its last layer)".into());
    }
    Ok(out)
}

/// A bake's key: a stable hash of the bytes `parts` (each length-prefixed, so that parts
/// cannot run into each other).
#[must_use]
pub fn bake_key<'a>(parts: impl IntoIterator<Item = &'a [u8]>) -> u64 {
    let mut lo = crc32fast::Hasher::new();
    let mut hi = crc32fast::Hasher::new_with_initial(0x9e37_79b9);
    for p in parts {
        for h in [&mut lo, &mut hi] {
            h.update(&(p.len() as u64).to_le_bytes());
            h.update(p);
        }
    }
    (u64::from(hi.finalize()) << 32) | u64::from(lo.finalize())
}

/// Whether `path` names a file the cache wrote (for tools that clean a folder).
#[must_use]
pub fn is_atlas_cache(path: &Path) -> bool {
    let mut head = [0u8; 8];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut head)).is_ok() && &head == MAGIC
}

#[cfg(test)]
mod tests {
    use super::*;

    fn atlases(size: AtlasSize) -> (Vec<u8>, Vec<u8>) {
        let n = size.atlas_bytes();
        // Mostly transparent, like a bake: a few texels set.
        let normal: Vec<u8> = (0..n).map(|i| if i % 97 == 0 { (i % 251) as u8 } else { 0 }).collect();
        let uv: Vec<u8> = (0..n).map(|i| if i % 89 == 0 { (i % 241) as u8 } else { 0 }).collect();
        (normal, uv)
    }

    /// The atlases as `AtlasCache::read` hands them over, put together again.
    fn read(cache: &AtlasCache, key: u64, size: AtlasSize) -> Result<(Vec<u8>, Vec<u8>), String> {
        let (mut normal, mut uv) = (vec![0u8; size.atlas_bytes()], vec![0u8; size.atlas_bytes()]);
        let layer = size.atlas_bytes() / size.layers as usize;
        let mut next = [0u32; 2];
        cache.read(key, size, |atlas, first, texels| {
            assert_eq!(first, next[atlas], "batches in order");
            next[atlas] += (texels.len() / layer) as u32;
            let out = if atlas == 0 { &mut normal } else { &mut uv };
            out[first as usize * layer..][..texels.len()].copy_from_slice(texels);
        })?;
        assert_eq!(next, [size.layers; 2], "every layer handed over");
        Ok((normal, uv))
    }

    #[test]
    fn a_written_bake_reads_back_bit_for_bit_and_any_other_bake_or_damage_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let cache = AtlasCache { folder: dir.path().join("new folder"), build: "b".into() };
        let size = AtlasSize { width: 24, height: 16, layers: 3 };
        let (normal, uv) = atlases(size);
        let path = cache.write(7, size, &normal, &uv).unwrap();
        assert!(is_atlas_cache(&path));
        assert!(std::fs::metadata(&path).unwrap().len() < (normal.len() / 2) as u64, "compressed");
        assert_eq!(read(&cache, 7, size).unwrap(), (normal.clone(), uv.clone()));
        // More layers than one batch: handed over in order, each batch once.
        let big = AtlasSize { width: 8, height: 4, layers: BATCH as u32 * 2 + 3 };
        let (bn, bu) = atlases(big);
        cache.write(11, big, &bn, &bu).unwrap();
        assert_eq!(read(&cache, 11, big).unwrap(), (bn, bu));
        // Another key (a file renamed by hand) or another size: refused.
        std::fs::copy(&path, cache.path(8)).unwrap();
        assert!(read(&cache, 8, size).unwrap_err().contains("another bake"));
        assert!(read(&cache, 7, AtlasSize { layers: 4, ..size }).unwrap_err().contains("another size"));
        assert_eq!(read(&cache, 9, size).unwrap_err(), "not baked yet");
        // No flipped byte ever yields other texels: it is refused (header, a block's length,
        // checksum, texels) or, where it only moves an LZ4 match onto equal bytes, gives the
        // same ones. Most flips are refused.
        let good = std::fs::read(&path).unwrap();
        let mut refused = 0;
        for at in 0..good.len() {
            let mut bad = good.clone();
            bad[at] ^= 0x5a;
            std::fs::write(&path, &bad).unwrap();
            match read(&cache, 7, size) {
                Err(_) => refused += 1,
                Ok(back) => assert!(back == (normal.clone(), uv.clone()), "flip at byte {at} read other texels"),
            }
        }
        assert!(refused * 10 > good.len() * 9, "{refused} of {} flips refused", good.len());
        // Cut short, or with bytes after its end: refused.
        std::fs::write(&path, &good[..good.len() / 2]).unwrap();
        assert!(read(&cache, 7, size).unwrap_err().contains("damaged"));
        std::fs::write(&path, [good.as_slice(), b"x"].concat()).unwrap();
        assert!(read(&cache, 7, size).unwrap_err().contains("damaged"));
        // Only the newest bakes stay, and nothing the cache did not write is touched.
        let notes = cache.folder.join("notes.atlas");
        std::fs::write(&notes, b"mine").unwrap();
        for k in 100..100 + KEPT as u64 + 2 {
            cache.write(k, size, &normal, &uv).unwrap();
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let mut left: Vec<String> = std::fs::read_dir(&cache.folder)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("impostors-"))
            .collect();
        left.sort();
        let newest: Vec<String> = (102..100 + KEPT as u64 + 2)
            .map(|k| cache.path(k).file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(left, newest, "the {KEPT} newest bakes");
        assert_eq!(std::fs::read(&notes).unwrap(), b"mine");
        // Not a cache at all.
        std::fs::write(&path, b"notes").unwrap();
        assert!(!is_atlas_cache(&path));
        assert!(read(&cache, 7, size).unwrap_err().contains("not an impostor atlas cache"));
    }

    #[test]
    fn the_key_changes_with_any_part_and_with_how_the_parts_are_cut() {
        let k = bake_key([b"ab".as_slice(), b"c"]);
        assert_eq!(k, bake_key([b"ab".as_slice(), b"c"]));
        assert_ne!(k, bake_key([b"a".as_slice(), b"bc"]));
        assert_ne!(k, bake_key([b"ab".as_slice(), b"d"]));
        assert_ne!(k, bake_key([b"ab".as_slice()]));
    }
}
