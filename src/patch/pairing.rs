//! Step 1 of the exogenous trajectories (book 7.7.3, initialization): connect every input to
//! an output of another face.
//!
//! The book pairs at random. We pair by the least total cost, an optimal assignment
//! (Kuhn–Munkres), over a cost the caller gives: how unlike a pedestrian's walk each input →
//! output pair would be (turns, detours, speed away from the preferred one; see
//! `velocity::pairing_cost`). Random pairing makes walkers curl; a least-cost one sends them
//! on along the street, and turns only as many as the patterns' counts force to turn.

use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

use super::crossings::Crossing;

/// Fixed-point scale of the costs handed to the assignment (it needs an ordered integer
/// weight): 1e-4 of a cost unit.
const COST_SCALE: f32 = 1e4;
/// Weight of a pair that may not be used (input and output on one face): more than any sum
/// of allowed costs, so an optimum that holds one proves there is no perfect matching.
const FORBIDDEN: i64 = 1 << 50;

/// The least-cost perfect matching of inputs to outputs of other faces: `pairing[i]` is the
/// output of input `i`. `None` when there is none (Hall's condition fails: too many inputs
/// of one face for the outputs elsewhere). Costs are clamped to `[0, 1e6]`; a NaN cost is
/// taken as 1e6. Deterministic: the same costs give the same pairing.
pub(super) fn pair(ins: &[Crossing], outs: &[Crossing], cost: &dyn Fn(usize, usize) -> f32) -> Option<Vec<usize>> {
    let n = ins.len();
    if n == 0 || outs.len() != n {
        return (n == 0 && outs.is_empty()).then(Vec::new);
    }
    let weights = Matrix::from_fn(n, n, |(i, o)| {
        if ins[i].at.face == outs[o].at.face {
            FORBIDDEN
        } else {
            let c = cost(i, o);
            let c = if c.is_nan() { 1e6 } else { c.clamp(0.0, 1e6) };
            (c * COST_SCALE).round() as i64
        }
    });
    let (_, pairing) = kuhn_munkres_min(&weights);
    pairing.iter().enumerate().all(|(i, &o)| weights[(i, o)] < FORBIDDEN).then_some(pairing)
}

pub(super) fn shuffle<T>(v: &mut [T], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec2;
    use rand::SeedableRng;

    use super::*;
    use crate::patch::trajectory::IoRef;

    fn crossing(face: u16) -> Crossing {
        Crossing { at: IoRef { face, point: 0 }, position: Vec2::ZERO, velocity: Vec2::X, t: 0.0, hold: 0.0 }
    }

    /// Every permutation of `0..n` (Heap's algorithm), for the brute-force oracle.
    fn permutations(n: usize) -> Vec<Vec<usize>> {
        fn heap(k: usize, v: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
            if k <= 1 {
                out.push(v.clone());
                return;
            }
            for i in 0..k {
                heap(k - 1, v, out);
                let j = if k.is_multiple_of(2) { i } else { 0 };
                v.swap(j, k - 1);
            }
        }
        let mut out = Vec::new();
        heap(n, &mut (0..n).collect(), &mut out);
        out
    }

    #[test]
    fn the_pairing_costs_what_the_cheapest_permutation_costs() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for case in 0..200 {
            let n = 1 + case % 7;
            let faces = 2 + case % 3;
            let ins: Vec<Crossing> = (0..n).map(|_| crossing(rng.random_range(0..faces) as u16)).collect();
            let outs: Vec<Crossing> = (0..n).map(|_| crossing(rng.random_range(0..faces) as u16)).collect();
            let table: Vec<f32> = (0..n * n).map(|_| rng.random_range(0.0..3.0f32)).collect();
            let cost = |i: usize, o: usize| table[i * n + o];
            let allowed = |p: &[usize]| p.iter().enumerate().all(|(i, &o)| ins[i].at.face != outs[o].at.face);
            let total = |p: &[usize]| p.iter().enumerate().map(|(i, &o)| cost(i, o)).sum::<f32>();
            let best = permutations(n).into_iter().filter(|p| allowed(p)).map(|p| total(&p)).reduce(f32::min);
            match (pair(&ins, &outs, &cost), best) {
                (Some(p), Some(best)) => {
                    assert!(allowed(&p), "case {case}: a same-face pair");
                    let mut seen = p.clone();
                    seen.sort_unstable();
                    assert_eq!(seen, (0..n).collect::<Vec<_>>(), "case {case}: not a permutation");
                    // Costs are rounded to 1e-4 each before the assignment.
                    assert!(total(&p) <= best + n as f32 * 1e-4, "case {case}: {} > {best}", total(&p));
                }
                (None, None) => {}
                (got, best) => panic!("case {case}: pairing {got:?}, cheapest allowed {best:?}"),
            }
        }
    }

    #[test]
    fn a_face_with_more_inputs_than_outputs_elsewhere_has_no_pairing() {
        let ins = [crossing(0), crossing(0), crossing(1)];
        let outs = [crossing(1), crossing(0), crossing(0)];
        assert_eq!(pair(&ins, &outs, &|_, _| 1.0), None);
        assert_eq!(pair(&[], &[], &|_, _| 1.0), Some(Vec::new()));
    }

    #[test]
    fn nan_and_huge_costs_do_not_break_the_pairing() {
        let ins = [crossing(0), crossing(1)];
        let outs = [crossing(1), crossing(0)];
        assert_eq!(pair(&ins, &outs, &|_, _| f32::NAN), Some(vec![0, 1]));
        assert_eq!(pair(&ins, &outs, &|_, _| f32::INFINITY), Some(vec![0, 1]));
    }
}
