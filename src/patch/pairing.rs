//! Step 1 of the exogenous trajectories (book 7.7.3, initialization): connect every input to
//! an output of another face.
//!
//! A perfect matching of inputs to outputs of other faces by Kuhn's augmenting paths in a
//! seeded order (always found when assembly passed: Hall's condition holds), then random
//! swaps that bring each walker's straight-line speed toward its preferred speed (drawn as
//! 1.3 ± 0.2 m/s by default). The book pairs at random; the swaps are our choice, so that
//! fewer walkers need detours.

use rand::RngExt;
use rand::rngs::ChaCha8Rng;

use super::crossings::Crossing;

/// Bipartite matching of inputs to outputs of other faces (Kuhn's augmenting paths in a
/// seeded order), then random swaps that bring walkers closer to their preferred speed.
pub(super) fn pair(
    ins: &[Crossing],
    outs: &[Crossing],
    cost: &dyn Fn(usize, usize) -> f32,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<usize>> {
    let n = ins.len();
    let allowed = |i: usize, o: usize| ins[i].at.face != outs[o].at.face;
    let mut order: Vec<usize> = (0..n).collect();
    let mut out_order: Vec<usize> = (0..n).collect();
    shuffle(&mut order, rng);
    shuffle(&mut out_order, rng);
    let mut owner: Vec<Option<usize>> = vec![None; n];
    fn augment(
        i: usize,
        seen: &mut [bool],
        owner: &mut [Option<usize>],
        out_order: &[usize],
        allowed: &dyn Fn(usize, usize) -> bool,
    ) -> bool {
        for &o in out_order {
            if allowed(i, o) && !seen[o] {
                seen[o] = true;
                if owner[o].is_none_or(|j| augment(j, seen, owner, out_order, allowed)) {
                    owner[o] = Some(i);
                    return true;
                }
            }
        }
        false
    }
    // Most inputs find a free output at once; augmenting paths only for the rest.
    let mut seen = vec![false; n];
    for &i in &order {
        if let Some(&o) = out_order.iter().find(|&&o| owner[o].is_none() && allowed(i, o)) {
            owner[o] = Some(i);
            continue;
        }
        seen.fill(false);
        if !augment(i, &mut seen, &mut owner, &out_order, &allowed) {
            return None;
        }
    }
    let mut of_input = vec![0usize; n];
    for (o, i) in owner.iter().enumerate() {
        of_input[i.expect("perfect matching")] = o;
    }
    if n >= 2 {
        for _ in 0..(n * n * 4).min(4000) {
            let i = rng.random_range(0..n);
            let j = rng.random_range(0..n);
            let (oi, oj) = (of_input[i], of_input[j]);
            if i == j || !allowed(i, oj) || !allowed(j, oi) {
                continue;
            }
            if cost(i, oj) + cost(j, oi) < cost(i, oi) + cost(j, oj) {
                of_input.swap(i, j);
            }
        }
    }
    Some(of_input)
}

pub(super) fn shuffle<T>(v: &mut [T], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}
