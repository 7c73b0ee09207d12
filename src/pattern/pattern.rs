use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::io_point::{IoPoint, Side};
use crate::geom::{Motion, closest_approach};
use crate::limits::CROSSING_HORIZON;

/// The concrete boundary conditions of one edge: crossings over one period.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pattern {
    /// Spec name (the RON file's `name`).
    pub name: String,
    /// Which generated variant of the spec this is.
    pub variant: u32,
    /// Edge length, metres.
    pub length: f32,
    /// Period π, seconds.
    pub period: f64,
    /// The crossings of one period (as generated, sorted by `t`, then `u`).
    pub points: Vec<IoPoint>,
}

impl Pattern {
    /// A pattern without crossings (façades, blank walls).
    #[must_use]
    pub fn empty(length: f32, period: f64) -> Self {
        Self { name: "empty".into(), variant: 0, length, period, points: Vec::new() }
    }

    /// Number of crossings toward `side`.
    #[must_use]
    pub fn count_toward(&self, side: Side) -> usize {
        self.points.iter().filter(|p| p.toward == side).count()
    }

    /// Stable identifier used in library keys: `name#variant@length`. The length is part of
    /// it because the same variant of a spec on edges of other lengths has other points.
    /// It does not record an [`inset`](Pattern::inset): only the top-down city insets
    /// patterns, and it keys its cells by index, never by pattern ids.
    #[must_use]
    pub fn id(&self) -> String {
        format!("{}#{}@{:.2}", self.name, self.variant, self.length)
    }

    /// This pattern (made for an edge shorter by `start + end`) on the whole edge: every
    /// crossing moved `start` metres along, `start` and `end` kept free at the ends. For an
    /// edge whose end is a flat vertex of a patch, where a held walker would come within a
    /// body radius of the next face's line (`r / sin θ` from the vertex).
    #[must_use]
    pub fn inset(mut self, start: f32, end: f32) -> Self {
        for p in &mut self.points {
            p.u += start;
        }
        self.length += start + end;
        self
    }
}

/// Whether two crossings of the same edge come closer than `min_distance` while both walkers
/// are held on the edge normal (within [`CROSSING_HORIZON`] of their crossing, on either side
/// of the edge), in periodic time.
#[must_use]
pub fn crossings_conflict(a: &IoPoint, b: &IoPoint, period: f64, min_distance: f64) -> bool {
    // Edge frame: x along the edge, y along its left normal.
    let track = |p: &IoPoint, shift: f64| -> ([f64; 2], [DVec2; 2]) {
        let vy = match p.toward {
            Side::Left => f64::from(p.speed),
            Side::Right => -f64::from(p.speed),
        };
        let h = CROSSING_HORIZON;
        let x = f64::from(p.u);
        ([p.t + shift - h, p.t + shift + h], [DVec2::new(x, -vy * h), DVec2::new(x, vy * h)])
    };
    let (ta, pa) = track(a, 0.0);
    let pa32 = pa.map(|p| p.as_vec2());
    // Every period shift at which the two held stretches (2 × horizon long) can overlap.
    let shifts = (2.0 * CROSSING_HORIZON / period).ceil() as i64 + 1;
    for k in -shifts..=shifts {
        let (tb, pb) = track(b, k as f64 * period);
        let pb32 = pb.map(|p| p.as_vec2());
        let ma = Motion { times: &ta, points: &pa32, shift: 0.0 };
        let mb = Motion { times: &tb, points: &pb32, shift: 0.0 };
        if let Some((d, _)) = closest_approach(ma, mb)
            && d < min_distance
        {
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(u: f32, t: f64, toward: Side) -> IoPoint {
        IoPoint { u, t, toward, speed: 1.3 }
    }

    #[test]
    fn same_place_same_time_conflicts() {
        assert!(crossings_conflict(&p(2.0, 1.0, Side::Left), &p(2.0, 1.0, Side::Right), 10.0, 0.6));
    }

    #[test]
    fn apart_in_space_or_time_is_fine() {
        assert!(!crossings_conflict(&p(2.0, 1.0, Side::Left), &p(3.0, 1.0, Side::Left), 10.0, 0.6));
        assert!(!crossings_conflict(&p(2.0, 1.0, Side::Left), &p(2.0, 4.0, Side::Right), 10.0, 0.6));
    }

    #[test]
    fn conflict_wraps_around_the_period() {
        assert!(crossings_conflict(&p(2.0, 9.9, Side::Left), &p(2.0, 0.05, Side::Right), 10.0, 0.6));
    }

    #[test]
    fn an_inset_pattern_keeps_its_ends_free_and_its_crossings_as_they_were() {
        let made = Pattern {
            name: "street_random".into(),
            variant: 3,
            length: 6.0,
            period: 10.0,
            points: vec![p(0.3, 1.0, Side::Left), p(5.7, 4.0, Side::Right)],
        };
        let inset = made.clone().inset(2.5, 1.0);
        assert_eq!(inset.length, 9.5);
        let us: Vec<f32> = inset.points.iter().map(|q| q.u).collect();
        assert_eq!(us, [2.8, 8.2]);
        assert!(us.iter().all(|&u| (2.5..=9.5 - 1.0).contains(&u)));
        // Times, sides and speeds are the made pattern's.
        for (a, b) in made.points.iter().zip(&inset.points) {
            assert_eq!((a.t, a.toward, a.speed), (b.t, b.toward, b.speed));
        }
        assert_eq!(made.clone().inset(0.0, 0.0), made);
    }
}
