//! Repairs of simplified index buffers: the fins and pinches that meshoptimizer's edge
//! collapses leave on thin parts, and the closure test the LOD chain retries on.

use std::collections::HashMap;

use glam::Vec3;

/// Removes pairs of triangles on the same three vertices: the zero-volume fins that edge
/// collapses leave where a thin tube (a finger) flattens. Without them the surface is closed
/// again; an odd count keeps one triangle.
pub(super) fn remove_fins(indices: &[u32]) -> Vec<u32> {
    let key = |t: &[u32]| {
        let mut k = [t[0], t[1], t[2]];
        k.sort_unstable();
        k
    };
    let mut count: HashMap<[u32; 3], u32> = HashMap::new();
    for t in indices.chunks_exact(3) {
        *count.entry(key(t)).or_insert(0) += 1;
    }
    let mut out = Vec::with_capacity(indices.len());
    for t in indices.chunks_exact(3) {
        let c = count.get_mut(&key(t)).map_or(0, |c| std::mem::replace(c, 0));
        if c % 2 == 1 {
            out.extend_from_slice(t);
        }
    }
    out
}

/// Directed edges of `indices` that break closure: used more than once, or without a reverse.
/// Sorted, so repairs that pick among them stay deterministic.
fn bad_edges(indices: &[u32]) -> Vec<(u32, u32)> {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(indices.len());
    for t in indices.chunks_exact(3) {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    let mut bad: Vec<(u32, u32)> =
        directed.iter().filter(|&(&(a, b), &n)| n != 1 || directed.get(&(b, a)) != Some(&1)).map(|(&e, _)| e).collect();
    bad.sort_unstable();
    bad
}

/// Repairs pinches: where an edge collapse pressed two sheets of the surface together (the arm
/// against the torso at the armpit of a coarse LOD), an edge has four triangles. Collapsing that
/// edge into one of its ends removes them and leaves the sheets touching at a single vertex, so
/// every edge is shared by two consistently oriented triangles again. A collapse is kept only if
/// it flips no triangle and leaves fewer broken edges; a few rounds handle several pinches.
pub(super) fn repair_pinches(indices: &[u32], positions: &[[f32; 3]]) -> Vec<u32> {
    let mut out = indices.to_vec();
    let mut bad = bad_edges(&out);
    for _ in 0..8 {
        let Some(&(a, b)) = bad.first() else { break };
        let normal = |t: &[u32]| {
            let [p, q, r] = [t[0], t[1], t[2]].map(|i| Vec3::from(positions[i as usize]));
            (q - p).cross(r - p)
        };
        let collapse = |from: u32, to: u32| -> Option<Vec<u32>> {
            let mut next = Vec::with_capacity(out.len());
            for t in out.chunks_exact(3) {
                if !t.contains(&from) {
                    next.extend_from_slice(t);
                    continue;
                }
                if t.contains(&to) {
                    continue;
                }
                let moved = t.iter().map(|&i| if i == from { to } else { i }).collect::<Vec<_>>();
                if normal(&moved).dot(normal(t)) <= 0.0 {
                    return None;
                }
                next.extend_from_slice(&moved);
            }
            Some(remove_fins(&next))
        };
        let repaired = [(b, a), (a, b)]
            .into_iter()
            .filter_map(|(from, to)| collapse(from, to))
            .map(|next| {
                let nb = bad_edges(&next);
                (next, nb)
            })
            .find(|(_, nb)| nb.len() < bad.len());
        match repaired {
            Some((next, nb)) => {
                out = next;
                bad = nb;
            }
            None => break,
        }
    }
    out
}

/// Whether every directed edge of `indices` appears once and its reverse once.
pub(super) fn is_closed(indices: &[u32]) -> bool {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(indices.len());
    for t in indices.chunks_exact(3) {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
}
