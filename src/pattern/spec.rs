//! Pattern specs (book 7.7.4 pattern types) and their seeded generator.

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::io_point::{IoPoint, Side};
use super::pattern::{Pattern, crossings_conflict};
use crate::limits::WalkerLimits;

/// A sub-range given as fractions (0..1) of an edge's length or of the period.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Span {
    /// Start, as a fraction in `[0, 1)`.
    pub from: f32,
    /// End, as a fraction in `(from, 1]`.
    pub to: f32,
}

impl Span {
    /// The whole edge, or the whole period: `0..1`.
    pub const FULL: Span = Span { from: 0.0, to: 1.0 };
}

/// A lane of a space distribution: crossings only within `span`, all toward one side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lane {
    /// Where along the edge, as fractions of its length.
    pub span: Span,
    /// The side every crossing of the lane goes toward.
    pub toward: Side,
    /// Crossings per period.
    pub count: u32,
}

/// The pattern types of book 7.7.4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum PatternKind {
    /// No crossings: façades and walls.
    Empty,
    /// All crossings toward one side.
    OneWay {
        /// Crossings per period.
        count: u32,
        /// The side they all go toward.
        toward: Side,
    },
    /// Crossings limited in space: doors (one narrow lane each way), lanes of a crowded street.
    Space {
        /// The lanes, at most [`MAX_SPANS`].
        lanes: Vec<Lane>,
    },
    /// Crossings limited in time to windows of the period (a zebra crossing's green phase),
    /// `per_side` each way.
    Time {
        /// The windows, as fractions of the period: 1 to [`MAX_SPANS`].
        windows: Vec<Span>,
        /// Crossings toward each side per period.
        per_side: u32,
    },
    /// Crossings anywhere, any time, `per_side` each way.
    Random {
        /// Crossings toward each side per period.
        per_side: u32,
    },
}

/// When in the period a pattern's crossings lie.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Timing {
    /// Any time (the book's patterns): each crossing's time drawn on its own.
    #[default]
    Random,
    /// A steady headway: the crossings of each lane (of each side, for `Random` and `OneWay`
    /// kinds) are evenly spaced over the period, from a seeded start (each variant its own).
    /// Two such edges of a patch then offer a lane's walkers crossing times spaced one
    /// headway apart, all with the same offset: with a headway shorter than the spread of
    /// comfortable crossing times, every walker of the lane can go straight on at a walking
    /// speed, and a row of patches carries a straight flow instead of walkers who must dawdle
    /// or detour. Where a short edge has no
    /// room at a crossing's time, it gives way (after 20 draws; from 200 on, by up to half the headway, i.e. any time). Not for
    /// `Time` kinds.
    Steady,
}

/// A pattern spec: one RON file in `patterns/`. Unknown fields are refused (here and in the
/// types it holds): a misspelt optional field would otherwise fall back to its default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatternSpec {
    /// Name templates and the data set know the spec by (unique among the pattern files); it
    /// also seeds the generator.
    pub name: String,
    /// What the pattern is for, in words (optional, empty by default).
    #[serde(default)]
    pub description: String,
    /// The pattern type: where and when its crossings may lie.
    pub kind: PatternKind,
    /// Crossing speed range along the edge normal, m/s.
    #[serde(default = "default_speed")]
    pub speed: (f32, f32),
    /// No crossing closer than this to either end of the edge, metres (default 1.2): two
    /// walkers crossing the two faces of a corner at once would meet there.
    #[serde(default = "default_end_margin")]
    pub end_margin: f32,
    /// When in the period the crossings lie (default [`Timing::Random`]).
    #[serde(default)]
    pub timing: Timing,
}

fn default_end_margin() -> f32 {
    1.2
}

/// Most crossings one pattern may hold per period.
pub const MAX_CROSSINGS: u32 = 10_000;

/// Crossing speeds a pattern may ask for, m/s (a range `(low, high)` inside it): the walkers'
/// `v_min` and `v_max`. A walker is held on the edge normal at its crossing speed, so a speed
/// outside them can never be baked; refusing it at load names the file instead of failing
/// every bake later.
pub const SPEED_RANGE: (f32, f32) = (WalkerLimits::DEFAULT.v_min, WalkerLimits::DEFAULT.v_max);

/// Longest end margin of a pattern, metres.
pub const MAX_END_MARGIN: f32 = 50.0;

/// Most time windows of a time distribution, and most lanes of a space distribution.
pub const MAX_SPANS: usize = 100;

fn default_speed() -> (f32, f32) {
    (1.1, 1.5)
}

/// Why a spec could not be turned into a pattern.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PatternError {
    /// A lane (or the whole edge) has no room left once the end margins (at least a walker
    /// radius) are kept from both ends: use a longer edge, a smaller `end_margin` or a wider span.
    #[error(
        "pattern `{name}`: an edge of {length:.2} m leaves no room for a walker of radius {radius} m in span {from:.2}..{to:.2}"
    )]
    EdgeTooShort {
        /// The spec's name.
        name: String,
        /// Edge length, metres.
        length: f32,
        /// Walker radius, metres.
        radius: f32,
        /// Start of the span, as a fraction of the edge.
        from: f32,
        /// End of the span, as a fraction of the edge.
        to: f32,
    },
    /// A crossing found no place in 400 draws where its held walker keeps 2r + 10 cm from
    /// those already placed: lower the count or lengthen the edge.
    #[error(
        "pattern `{name}`: only {placed} of {wanted} crossings fit on {length:.2} m without two walkers meeting; lower the count or lengthen the edge"
    )]
    TooDense {
        /// The spec's name.
        name: String,
        /// Crossings placed before giving up.
        placed: usize,
        /// Crossings the spec asks for per period.
        wanted: usize,
        /// Edge length, metres.
        length: f32,
    },
    /// The spec fails [`PatternSpec::validate`]: a field out of range; fix the RON file.
    #[error("pattern `{name}`: {what}")]
    Invalid {
        /// The spec's name.
        name: String,
        /// Which field is wrong, its value and the range it must lie in.
        what: String,
    },
}

/// Stable 64-bit FNV-1a, so seeds derived from names never change between builds.
#[must_use]
pub fn stable_hash(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

impl PatternSpec {
    /// Checks ranges and speeds; returns a message naming the problem.
    pub fn validate(&self) -> Result<(), PatternError> {
        let bad = |what: String| Err(PatternError::Invalid { name: self.name.clone(), what });
        let (lo, hi) = self.speed;
        let (min, max) = SPEED_RANGE;
        if !(lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max) {
            return bad(format!(
                "field `speed` = ({lo}, {hi}) is out of range: it must be (low, high) m/s with {min} ≤ low ≤ high ≤ {max} (the walkers' v_min and v_max)"
            ));
        }
        let (l, r) = self.counts();
        if l + r > u64::from(MAX_CROSSINGS) {
            return bad(format!(
                "the counts of field `kind` make {} crossings per period: at most {MAX_CROSSINGS} (0..={MAX_CROSSINGS} in all)",
                l + r
            ));
        }
        if !(self.end_margin.is_finite() && (0.0..=MAX_END_MARGIN).contains(&self.end_margin)) {
            return bad(format!(
                "field `end_margin` = {} is out of range: it must be a length in [0, {MAX_END_MARGIN}] m",
                self.end_margin
            ));
        }
        let span_ok =
            |s: &Span| s.from.is_finite() && s.to.is_finite() && 0.0 <= s.from && s.from < s.to && s.to <= 1.0;
        match &self.kind {
            PatternKind::Space { lanes } => {
                if lanes.len() > MAX_SPANS {
                    return bad(format!("field `lanes`: {} lanes, at most {MAX_SPANS}", lanes.len()));
                }
                if let Some((i, l)) = lanes.iter().enumerate().find(|(_, l)| !span_ok(&l.span)) {
                    return bad(format!(
                        "field `lanes[{i}].span` = {}..{} is out of range: it must satisfy 0 ≤ from < to ≤ 1",
                        l.span.from, l.span.to
                    ));
                }
            }
            PatternKind::Time { windows, .. } => {
                if windows.is_empty() || windows.len() > MAX_SPANS {
                    return bad(format!(
                        "field `windows`: {} windows; a time distribution needs 1 to {MAX_SPANS}",
                        windows.len()
                    ));
                }
                if let Some((i, w)) = windows.iter().enumerate().find(|(_, w)| !span_ok(w)) {
                    return bad(format!(
                        "field `windows[{i}]` = {}..{} is out of range: it must satisfy 0 ≤ from < to ≤ 1",
                        w.from, w.to
                    ));
                }
            }
            _ => {}
        }
        if self.timing == Timing::Steady && matches!(self.kind, PatternKind::Time { .. }) {
            return bad(
                "field `timing` = Steady is for Random, Space and OneWay kinds; a Time kind's windows fix its times"
                    .into(),
            );
        }
        Ok(())
    }

    /// Number of crossings toward each side per period: (left, right).
    #[must_use]
    pub fn counts(&self) -> (u64, u64) {
        match &self.kind {
            PatternKind::Empty => (0, 0),
            PatternKind::OneWay { count, toward: Side::Left } => (u64::from(*count), 0),
            PatternKind::OneWay { count, toward: Side::Right } => (0, u64::from(*count)),
            PatternKind::Space { lanes } => lanes.iter().fold((0, 0), |(l, r), lane| match lane.toward {
                Side::Left => (l + u64::from(lane.count), r),
                Side::Right => (l, r + u64::from(lane.count)),
            }),
            PatternKind::Time { per_side, .. } | PatternKind::Random { per_side } => {
                (u64::from(*per_side), u64::from(*per_side))
            }
        }
    }

    /// Generates variant `variant` of this spec for an edge of `length` metres, seeded by
    /// `seed`, the spec's name and the variant. Crossings closer than a walker diameter (plus
    /// 10 cm) in space-time are never generated.
    pub fn generate(
        &self,
        length: f32,
        period: f64,
        seed: u64,
        variant: u32,
        radius: f32,
    ) -> Result<Pattern, PatternError> {
        self.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ stable_hash(self.name.as_bytes()) ^ (u64::from(variant) << 32));
        // (span of u as fraction, time windows, side, how many)
        let mut wanted: Vec<(Span, Vec<Span>, Side, u32)> = Vec::new();
        match &self.kind {
            PatternKind::Empty => {}
            PatternKind::OneWay { count, toward } => wanted.push((Span::FULL, vec![Span::FULL], *toward, *count)),
            PatternKind::Space { lanes } => {
                for l in lanes {
                    wanted.push((l.span, vec![Span::FULL], l.toward, l.count));
                }
            }
            PatternKind::Time { windows, per_side } => {
                wanted.push((Span::FULL, windows.clone(), Side::Left, *per_side));
                wanted.push((Span::FULL, windows.clone(), Side::Right, *per_side));
            }
            PatternKind::Random { per_side } => {
                wanted.push((Span::FULL, vec![Span::FULL], Side::Left, *per_side));
                wanted.push((Span::FULL, vec![Span::FULL], Side::Right, *per_side));
            }
        }
        // A steady lane's start, the variant's own (a start shared by every variant fits
        // the cells exactly but makes a row's lanes cross every edge at the same instants;
        // measured, it was no straighter). Drawn only for steady patterns, so that random
        // ones keep their draws (and their patches) as they were.
        let starts: Vec<f64> = match self.timing {
            Timing::Random => Vec::new(),
            Timing::Steady => wanted.iter().map(|w| rng.random_range(0.0..period / f64::from(w.3.max(1)))).collect(),
        };
        let mut placed_in = vec![0u32; wanted.len()];
        let total: usize = wanted.iter().map(|w| w.3 as usize).sum();
        let min_distance = 2.0 * f64::from(radius) + 0.1;
        let mut points: Vec<IoPoint> = Vec::with_capacity(total);
        // Interleave sides so that a crowded pattern does not favour the first lane.
        let mut queue: Vec<usize> = Vec::with_capacity(total);
        let max_count = wanted.iter().map(|w| w.3).max().unwrap_or(0);
        for i in 0..max_count {
            for (w, item) in wanted.iter().enumerate() {
                if i < item.3 {
                    queue.push(w);
                }
            }
        }
        for &w in &queue {
            let (span, windows, side, _) = &wanted[w];
            let end = self.end_margin.max(radius);
            let lo = (span.from * length).max(end);
            let hi = (span.to * length).min(length - end);
            if lo.partial_cmp(&hi).is_none_or(|o| o.is_ge()) {
                return Err(PatternError::EdgeTooShort {
                    name: self.name.clone(),
                    length,
                    radius,
                    from: span.from,
                    to: span.to,
                });
            }
            let mut placed = false;
            for attempt in 0..400u32 {
                let u = rng.random_range(lo..hi);
                let t = if let Some(&start) = starts.get(w) {
                    // On a short, crowded edge a steady crossing gives way, up to half the
                    // headway (any time), the more the longer it finds no room.
                    let headway = period / f64::from(wanted[w].3);
                    let give = 0.5 * headway * (f64::from(attempt.saturating_sub(20)) / 180.0).min(1.0);
                    let slot = start + headway * f64::from(placed_in[w]) + rng.random_range(-1.0..=1.0) * give;
                    slot.rem_euclid(period)
                } else {
                    let window = windows[rng.random_range(0..windows.len())];
                    period * f64::from(rng.random_range(window.from..window.to))
                };
                let t = if t >= period { 0.0 } else { t };
                let speed = if self.speed.0 < self.speed.1 {
                    rng.random_range(self.speed.0..self.speed.1)
                } else {
                    self.speed.0
                };
                let candidate = IoPoint { u, t, toward: *side, speed };
                if points.iter().all(|p| !crossings_conflict(p, &candidate, period, min_distance)) {
                    points.push(candidate);
                    placed_in[w] += 1;
                    placed = true;
                    break;
                }
            }
            if !placed {
                return Err(PatternError::TooDense {
                    name: self.name.clone(),
                    placed: points.len(),
                    wanted: total,
                    length,
                });
            }
        }
        points.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.u.total_cmp(&b.u)));
        Ok(Pattern { name: self.name.clone(), variant, length, period, points })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(kind: PatternKind) -> PatternSpec {
        PatternSpec {
            name: "test".into(),
            description: String::new(),
            kind,
            speed: (1.1, 1.5),
            end_margin: 0.3,
            timing: Timing::Random,
        }
    }

    #[test]
    fn random_is_balanced_and_deterministic() {
        let s = spec(PatternKind::Random { per_side: 4 });
        let a = s.generate(8.0, 10.0, 7, 0, 0.3).unwrap();
        let b = s.generate(8.0, 10.0, 7, 0, 0.3).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.count_toward(Side::Left), 4);
        assert_eq!(a.count_toward(Side::Right), 4);
        assert_ne!(a, s.generate(8.0, 10.0, 7, 1, 0.3).unwrap());
    }

    #[test]
    fn points_keep_apart_in_space_time() {
        let s = spec(PatternKind::Random { per_side: 6 });
        let p = s.generate(8.0, 10.0, 3, 0, 0.3).unwrap();
        for (i, a) in p.points.iter().enumerate() {
            for b in &p.points[i + 1..] {
                assert!(!crossings_conflict(a, b, 10.0, 0.7));
            }
        }
    }

    #[test]
    fn time_windows_are_respected() {
        let s = spec(PatternKind::Time { windows: vec![Span { from: 0.1, to: 0.4 }], per_side: 3 });
        let p = s.generate(8.0, 10.0, 1, 0, 0.3).unwrap();
        assert!(p.points.iter().all(|q| (1.0..=4.0).contains(&q.t)));
    }

    #[test]
    fn too_short_and_too_dense_are_typed_errors() {
        let s = spec(PatternKind::Random { per_side: 1 });
        assert!(matches!(s.generate(0.5, 10.0, 1, 0, 0.3), Err(PatternError::EdgeTooShort { .. })));
        let s = spec(PatternKind::Random { per_side: 200 });
        assert!(matches!(s.generate(2.0, 10.0, 1, 0, 0.3), Err(PatternError::TooDense { .. })));
    }

    /// Times of one side's crossings of `lane` (a span of u), sorted.
    fn lane_times(p: &Pattern, toward: Side, from: f32, to: f32) -> Vec<f64> {
        let mut t: Vec<f64> = p
            .points
            .iter()
            .filter(|q| q.toward == toward && (from * p.length..=to * p.length).contains(&q.u))
            .map(|q| q.t)
            .collect();
        t.sort_by(f64::total_cmp);
        t
    }

    #[test]
    fn steady_lanes_keep_an_even_headway_in_every_variant() {
        let lanes = vec![
            Lane { span: Span { from: 0.05, to: 0.45 }, toward: Side::Left, count: 3 },
            Lane { span: Span { from: 0.55, to: 0.95 }, toward: Side::Right, count: 4 },
        ];
        let mut s = spec(PatternKind::Space { lanes });
        s.timing = Timing::Steady;
        let (a, b) = (s.generate(8.0, 10.0, 7, 0, 0.3).unwrap(), s.generate(8.0, 10.0, 7, 1, 0.3).unwrap());
        for (toward, from, to, n) in [(Side::Left, 0.05, 0.45, 3), (Side::Right, 0.55, 0.95, 4)] {
            let times = lane_times(&a, toward, from, to);
            assert_eq!(times.len(), n);
            // Consecutive gaps, the last one around the period's end, all the headway.
            for k in 0..n {
                let gap = (times[(k + 1) % n] - times[k]).rem_euclid(10.0);
                assert!((gap - 10.0 / n as f64).abs() < 1e-9, "{toward:?}: gap {gap} in {times:?}");
            }
            let other = lane_times(&b, toward, from, to);
            for k in 0..n {
                let gap = (other[(k + 1) % n] - other[k]).rem_euclid(10.0);
                assert!((gap - 10.0 / n as f64).abs() < 1e-9, "variant 1, {toward:?}: gap {gap} in {other:?}");
            }
        }
        assert_ne!(a.points, b.points, "variants differ in place and speed");
        // A random pattern of the same spec does not keep a headway (the check above can fail).
        s.timing = Timing::Random;
        let r = s.generate(8.0, 10.0, 7, 0, 0.3).unwrap();
        let t = lane_times(&r, Side::Left, 0.05, 0.45);
        assert!((0..3).any(|k| ((t[(k + 1) % 3] - t[k]).rem_euclid(10.0) - 10.0 / 3.0).abs() > 1e-3));
    }

    #[test]
    fn a_steady_time_window_is_refused_by_name() {
        let mut s = spec(PatternKind::Time { windows: vec![Span { from: 0.0, to: 0.3 }], per_side: 2 });
        s.timing = Timing::Steady;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("`timing`") && e.contains("Time"), "{e}");
    }
}
