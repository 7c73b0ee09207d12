//! From the distance field to meshes: marching-tetrahedra extraction, one LOD's vertices
//! (normals, skin weights, regions, chart seams split) and the segmentation map.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use super::super::regions::SKIN;
use super::mesh::{BodyMesh, SEGMENTATION_SIZE, SegmentationMap};
use super::shape::{BodyModel, PARTS, Part};

impl BodyModel {
    /// Samples the SDF on a grid (only near the primitives) and extracts its zero set with
    /// marching tetrahedra: each cube splits into six tetrahedra about its main diagonal, the
    /// same split in every cube, so neighbouring cubes agree and the surface is closed and
    /// manifold; triangles are oriented from the integer grid, so orientation is exact.
    pub(super) fn extract(&self) -> (Vec<[f32; 3]>, Vec<u32>) {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for prim in &self.prims {
            lo = lo.min(prim.lo);
            hi = hi.max(prim.hi);
        }
        let cell = self.cell;
        lo -= Vec3::splat(2.0 * cell);
        hi += Vec3::splat(2.0 * cell);
        lo.y = lo.y.max(-2.0 * cell);
        let n = ((hi - lo) / cell).ceil().as_uvec3() + 1;
        let (nx, ny, nz) = (n.x as usize, n.y as usize, n.z as usize);
        let idx = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
        let point = |i: usize, j: usize, k: usize| lo + Vec3::new(i as f32, j as f32, k as f32) * cell;
        let mut values = vec![1.0_f32; nx * ny * nz];
        // Blocks of B³ points evaluate only the primitives that can reach them.
        const B: usize = 8;
        let mut list = Vec::with_capacity(self.prims.len());
        for bk in (0..nz).step_by(B) {
            for bj in (0..ny).step_by(B) {
                for bi in (0..nx).step_by(B) {
                    let blo = point(bi, bj, bk);
                    let bhi = point((bi + B - 1).min(nx - 1), (bj + B - 1).min(ny - 1), (bk + B - 1).min(nz - 1));
                    list.clear();
                    for (pi, prim) in self.prims.iter().enumerate() {
                        let m = Vec3::splat(prim.k + 2.0 * cell);
                        if prim.lo.cmple(bhi + m).all() && prim.hi.cmpge(blo - m).all() {
                            list.push(pi);
                        }
                    }
                    if list.is_empty() {
                        continue;
                    }
                    for k in bk..(bk + B).min(nz) {
                        for j in bj..(bj + B).min(ny) {
                            for i in bi..(bi + B).min(nx) {
                                let v = self.sdf_with(point(i, j, k), list.iter().copied());
                                // No exact zeros: every grid point is strictly in or out.
                                values[idx(i, j, k)] = if v == 0.0 { 1e-9 } else { v };
                            }
                        }
                    }
                }
            }
        }

        const TETS: [[usize; 4]; 6] =
            [[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]];
        let mut positions: Vec<[f32; 3]> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut edge_vertex: HashMap<u64, u32> = HashMap::new();
        let mut vertex = |ga: usize, gb: usize, pa: Vec3, pb: Vec3, fa: f32, fb: f32| -> u32 {
            let (ga, gb, pa, pb, fa, fb) = if ga < gb { (ga, gb, pa, pb, fa, fb) } else { (gb, ga, pb, pa, fb, fa) };
            let key = ((ga as u64) << 32) | gb as u64;
            *edge_vertex.entry(key).or_insert_with(|| {
                let den = fa - fb;
                let t = if den.abs() > 1e-12 { (fa / den).clamp(0.02, 0.98) } else { 0.5 };
                let q = pa + (pb - pa) * t;
                positions.push([q.x, q.y, q.z]);
                (positions.len() - 1) as u32
            })
        };
        let det = |a: [i32; 3], b: [i32; 3], c: [i32; 3], d: [i32; 3]| -> i32 {
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
            u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
        };
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let mut g = [0usize; 8];
                    let mut f = [0f32; 8];
                    let mut ip = [[0i32; 3]; 8];
                    let mut inside = 0;
                    for c in 0..8 {
                        let (di, dj, dk) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
                        g[c] = idx(i + di, j + dj, k + dk);
                        f[c] = values[g[c]];
                        ip[c] = [(i + di) as i32, (j + dj) as i32, (k + dk) as i32];
                        inside += usize::from(f[c] < 0.0);
                    }
                    if inside == 0 || inside == 8 {
                        continue;
                    }
                    for tet in TETS {
                        let ins: Vec<usize> = tet.iter().copied().filter(|&c| f[c] < 0.0).collect();
                        let outs: Vec<usize> = tet.iter().copied().filter(|&c| f[c] >= 0.0).collect();
                        let pos = |c: usize| point(ip[c][0] as usize, ip[c][1] as usize, ip[c][2] as usize);
                        let mut e = |a: usize, b: usize| vertex(g[a], g[b], pos(a), pos(b), f[a], f[b]);
                        match ins.len() {
                            1 | 3 => {
                                // `a` is the lone vertex; the triangle faces away from the inside.
                                let (a, mut rest) =
                                    if ins.len() == 1 { (ins[0], outs) } else { (outs[0], ins.clone()) };
                                let want_positive = ins.len() == 1;
                                if (det(ip[a], ip[rest[0]], ip[rest[1]], ip[rest[2]]) > 0) != want_positive {
                                    rest.swap(1, 2);
                                }
                                let t = [e(a, rest[0]), e(a, rest[1]), e(a, rest[2])];
                                indices.extend_from_slice(&t);
                            }
                            2 => {
                                let (a, b) = (ins[0], ins[1]);
                                let (mut c, mut d) = (outs[0], outs[1]);
                                if det(ip[a], ip[b], ip[c], ip[d]) < 0 {
                                    std::mem::swap(&mut c, &mut d);
                                }
                                let (ac, ad, bd, bc) = (e(a, c), e(a, d), e(b, d), e(b, c));
                                indices.extend_from_slice(&[ac, ad, bd, ac, bd, bc]);
                            }
                            _ => {}
                        }
                    }
                }
            }
        }
        (positions, indices)
    }

    /// Builds a LOD from the triangles `indices` of the extracted vertices: compacts the
    /// vertices, computes normals, skin weights and regions, then splits vertices where
    /// triangles of different charts (or both sides of a chart's seam) meet.
    pub(super) fn finish_lod(&self, all: &[[f32; 3]], indices: &[u32]) -> BodyMesh {
        let mut remap: HashMap<u32, u32> = HashMap::new();
        let mut source: Vec<u32> = Vec::new();
        for &i in indices {
            remap.entry(i).or_insert_with(|| {
                source.push(i);
                (source.len() - 1) as u32
            });
        }
        struct V {
            p: Vec3,
            n: Vec3,
            part: Part,
            joints: [u16; 4],
            weights: [f32; 4],
        }
        let verts: Vec<V> = source
            .iter()
            .map(|&i| {
                let p = Vec3::from(all[i as usize]);
                let d = self.distances(p);
                let (joints, weights) = self.skin(&d);
                V { p, n: self.normal(p), part: self.part_of(&d), joints, weights }
            })
            .collect();
        let mut mesh = BodyMesh::default();
        let mut split: HashMap<(u32, u8, bool), u32> = HashMap::new();
        for t in indices.chunks_exact(3) {
            let c = [remap[&t[0]], remap[&t[1]], remap[&t[2]]];
            let parts = c.map(|i| verts[i as usize].part);
            // The triangle's chart: the part most of its corners belong to.
            let part = if parts[1] == parts[2] { parts[1] } else { parts[0] };
            let chart = &self.charts[part as usize];
            let coords = c.map(|i| chart.coords(verts[i as usize].p));
            let (amin, amax) = coords.iter().fold((f32::MAX, f32::MIN), |(a, b), &(x, _)| (a.min(x), b.max(x)));
            let wraps = amax - amin > std::f32::consts::PI;
            for (k, &vi) in c.iter().enumerate() {
                // Across the seam, the corners on the negative side move to the end of the chart.
                let wrapped = wraps && coords[k].0 < 0.0;
                let key = (vi, part as u8, wrapped);
                let out = *split.entry(key).or_insert_with(|| {
                    let v = &verts[vi as usize];
                    let angle = if wrapped { std::f32::consts::PI } else { coords[k].0 };
                    mesh.positions.push(v.p);
                    mesh.normals.push(v.n);
                    mesh.uvs.push(chart.uv(angle, coords[k].1));
                    mesh.joints.push(v.joints);
                    mesh.weights.push(v.weights);
                    mesh.regions.push(self.region(part, v.p));
                    (mesh.positions.len() - 1) as u32
                });
                mesh.indices.push(out);
            }
        }
        mesh.indices = meshopt::optimize_vertex_cache(&mesh.indices, mesh.positions.len());
        mesh
    }

    /// Rasterises the LOD 0 charts into a label map: each texel takes the region of the
    /// surface point it maps to, so region borders are smooth curves, not vertex steps.
    pub(super) fn segmentation(&self, mesh: &BodyMesh) -> SegmentationMap {
        let size = SEGMENTATION_SIZE as usize;
        const EMPTY: u8 = u8::MAX;
        let mut labels = vec![EMPTY; size * size];
        let chart_of = |uv: Vec2| -> Part {
            PARTS
                .iter()
                .copied()
                .find(|&pt| {
                    let [u0, v0, w, h] = self.charts[pt as usize].rect;
                    uv.x >= u0 && uv.x < u0 + w && uv.y >= v0 && uv.y < v0 + h
                })
                .unwrap_or(Part::Torso)
        };
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
            let uv = [mesh.uvs[a], mesh.uvs[b], mesh.uvs[c]].map(|x| x * size as f32);
            let pos = [mesh.positions[a], mesh.positions[b], mesh.positions[c]];
            let part = chart_of((mesh.uvs[a] + mesh.uvs[b] + mesh.uvs[c]) / 3.0);
            let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
            if area.abs() < 1e-9 {
                continue;
            }
            let lo = uv[0].min(uv[1]).min(uv[2]).floor().max(Vec2::ZERO);
            let hi = uv[0].max(uv[1]).max(uv[2]).ceil().min(Vec2::splat(size as f32 - 1.0));
            for y in lo.y as usize..=hi.y as usize {
                for x in lo.x as usize..=hi.x as usize {
                    let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let w0 = (uv[2] - uv[1]).perp_dot(q - uv[1]) / area;
                    let w1 = (uv[0] - uv[2]).perp_dot(q - uv[2]) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < -1e-4 || w1 < -1e-4 || w2 < -1e-4 {
                        continue;
                    }
                    let p = pos[0] * w0 + pos[1] * w1 + pos[2] * w2;
                    labels[y * size + x] = self.region(part, p);
                }
            }
        }
        // Grow the charts by a few texels so filtered lookups at their edges stay right.
        for _ in 0..3 {
            let prev = labels.clone();
            for y in 0..size {
                for x in 0..size {
                    if prev[y * size + x] != EMPTY {
                        continue;
                    }
                    let nb = [(x.wrapping_sub(1), y), (x + 1, y), (x, y.wrapping_sub(1)), (x, y + 1)];
                    if let Some(&l) = nb
                        .iter()
                        .filter(|&&(i, j)| i < size && j < size)
                        .map(|&(i, j)| &prev[j * size + i])
                        .find(|&&l| l != EMPTY)
                    {
                        labels[y * size + x] = l;
                    }
                }
            }
        }
        for l in &mut labels {
            if *l == EMPTY {
                *l = SKIN;
            }
        }
        SegmentationMap { width: SEGMENTATION_SIZE, height: SEGMENTATION_SIZE, labels }
    }
}
