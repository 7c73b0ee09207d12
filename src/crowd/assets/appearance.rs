//! Appearance sets (book 7.2.1, ch. 3): per template, several colourings of the same body —
//! one colour per segmentation region (skin, hair, top, bottom, shoes) and an optional pattern
//! on the clothes — so that instances of one template look different.

use glam::Vec2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::regions::{BOTTOM, HAIR, REGION_COUNT, SHOES, SKIN, TOP};
use super::skeleton::HumanKind;

/// A pattern printed over one clothing region (TOP or BOTTOM), in that region's chart UVs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum PrintPattern {
    /// No pattern: every region in its own colour.
    Plain,
    /// Horizontal stripes: `period` stripes per unit of v, in `colour`.
    Stripes {
        /// Region label it is printed on: 2 (top) or 3 (bottom).
        region: u8,
        /// Stripes per unit of v; each is half print colour, half base colour.
        period: f32,
        /// Print colour, linear RGB in [0, 1].
        colour: [f32; 3],
    },
    /// A checkerboard of `period` cells per unit of u and v, in `colour`.
    Checks {
        /// Region label it is printed on: 2 (top) or 3 (bottom).
        region: u8,
        /// Cells per unit of u and of v.
        period: f32,
        /// Colour of every other cell, linear RGB in [0, 1]; the others keep the region's colour.
        colour: [f32; 3],
    },
}

/// One appearance set: linear RGB colours in [0, 1] per region, and a pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AppearanceSet {
    /// Name, unique per template: the template's name and a two-digit number, e.g. `woman_03`.
    pub name: String,
    /// Indexed by region label (SKIN, HAIR, TOP, BOTTOM, SHOES).
    pub colours: [[f32; 3]; REGION_COUNT],
    /// Print over one clothing region, or [`PrintPattern::Plain`].
    pub pattern: PrintPattern,
}

impl AppearanceSet {
    /// The colour of `region` at `uv` (the body's UVs).
    #[must_use]
    pub fn texel(&self, region: u8, uv: Vec2) -> [f32; 3] {
        let base = self.colours[usize::from(region).min(REGION_COUNT - 1)];
        match self.pattern {
            PrintPattern::Plain => base,
            PrintPattern::Stripes { region: r, period, colour } if r == region => {
                if (uv.y * period).rem_euclid(1.0) < 0.5 { colour } else { base }
            }
            PrintPattern::Checks { region: r, period, colour } if r == region => {
                let c = (uv.x * period).floor() + (uv.y * period).floor();
                if c.rem_euclid(2.0) < 1.0 { colour } else { base }
            }
            _ => base,
        }
    }
}

const SKIN_TONES: [[f32; 3]; 8] = [
    [0.96, 0.80, 0.69],
    [0.92, 0.72, 0.58],
    [0.87, 0.66, 0.50],
    [0.78, 0.57, 0.42],
    [0.66, 0.46, 0.32],
    [0.55, 0.37, 0.25],
    [0.42, 0.28, 0.19],
    [0.32, 0.21, 0.15],
];
const HAIR_COLOURS: [[f32; 3]; 7] = [
    [0.06, 0.05, 0.05],
    [0.20, 0.13, 0.08],
    [0.36, 0.24, 0.14],
    [0.55, 0.36, 0.20],
    [0.80, 0.65, 0.40],
    [0.55, 0.22, 0.10],
    [0.62, 0.62, 0.60],
];
const TOPS: [[f32; 3]; 12] = [
    [0.85, 0.85, 0.85],
    [0.12, 0.12, 0.14],
    [0.70, 0.12, 0.12],
    [0.15, 0.30, 0.60],
    [0.20, 0.45, 0.25],
    [0.90, 0.75, 0.20],
    [0.55, 0.30, 0.55],
    [0.95, 0.55, 0.25],
    [0.40, 0.55, 0.70],
    [0.50, 0.45, 0.38],
    [0.85, 0.45, 0.55],
    [0.10, 0.55, 0.55],
];
const BOTTOMS: [[f32; 3]; 8] = [
    [0.18, 0.25, 0.45],
    [0.25, 0.35, 0.55],
    [0.10, 0.10, 0.11],
    [0.60, 0.52, 0.38],
    [0.35, 0.35, 0.36],
    [0.30, 0.22, 0.15],
    [0.20, 0.30, 0.20],
    [0.55, 0.15, 0.20],
];
const SHOE_COLOURS: [[f32; 3]; 5] =
    [[0.08, 0.07, 0.07], [0.30, 0.18, 0.10], [0.90, 0.90, 0.88], [0.40, 0.40, 0.42], [0.15, 0.20, 0.40]];

/// `count` appearance sets of `kind`, deterministic (seeded by the kind), pairwise distinct.
#[must_use]
pub fn appearance_sets(kind: HumanKind, count: usize) -> Vec<AppearanceSet> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7e57_0000 + kind as u64);
    let mut out: Vec<AppearanceSet> = Vec::with_capacity(count);
    // Small jitter so two sets drawing the same palette entries still differ slightly; the
    // attempt cap keeps this total even if `count` exceeds what the palettes can make distinct.
    let jitter = |rng: &mut ChaCha8Rng, c: [f32; 3], amount: f32| -> [f32; 3] {
        let f = 1.0 + amount * (rng.random::<f32>() * 2.0 - 1.0);
        c.map(|x| (x * f).clamp(0.0, 1.0))
    };
    let mut attempts = 0;
    while out.len() < count && attempts < count * 20 + 20 {
        attempts += 1;
        let pick = |rng: &mut ChaCha8Rng, list: &[[f32; 3]]| list[rng.random_range(0..list.len())];
        let mut colours = [[0.0; 3]; REGION_COUNT];
        colours[usize::from(SKIN)] = {
            let c = pick(&mut rng, &SKIN_TONES);
            jitter(&mut rng, c, 0.04)
        };
        colours[usize::from(HAIR)] = {
            let c = pick(&mut rng, &HAIR_COLOURS);
            jitter(&mut rng, c, 0.08)
        };
        colours[usize::from(TOP)] = {
            let c = pick(&mut rng, &TOPS);
            jitter(&mut rng, c, 0.1)
        };
        colours[usize::from(BOTTOM)] = {
            let c = pick(&mut rng, &BOTTOMS);
            jitter(&mut rng, c, 0.1)
        };
        colours[usize::from(SHOES)] = {
            let c = pick(&mut rng, &SHOE_COLOURS);
            jitter(&mut rng, c, 0.1)
        };
        if kind == HumanKind::Child && rng.random_bool(0.5) {
            // Children: brighter clothes more often.
            colours[usize::from(TOP)] = pick(&mut rng, &TOPS[2..8]);
        }
        let pattern = match rng.random_range(0..6) {
            0 => PrintPattern::Stripes {
                region: TOP,
                period: rng.random_range(12.0..30.0),
                colour: pick(&mut rng, &TOPS),
            },
            1 => PrintPattern::Checks {
                region: TOP,
                period: rng.random_range(20.0..40.0),
                colour: pick(&mut rng, &TOPS),
            },
            2 => PrintPattern::Checks {
                region: BOTTOM,
                period: rng.random_range(30.0..50.0),
                colour: pick(&mut rng, &BOTTOMS),
            },
            _ => PrintPattern::Plain,
        };
        let set = AppearanceSet { name: format!("{}_{:02}", kind.name(), out.len()), colours, pattern };
        // Distinct: no two sets share the same skin, top and bottom.
        let clash = out.iter().any(|o| {
            [SKIN, TOP, BOTTOM].iter().all(|&r| {
                let (a, b) = (o.colours[usize::from(r)], set.colours[usize::from(r)]);
                a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 0.05)
            })
        });
        if !clash {
            out.push(set);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_least_eight_distinct_deterministic_sets_per_template() {
        for kind in HumanKind::ALL {
            let sets = appearance_sets(kind, 10);
            assert!(sets.len() >= 8, "{kind:?}");
            assert_eq!(sets, appearance_sets(kind, 10));
            for (i, a) in sets.iter().enumerate() {
                for b in &sets[i + 1..] {
                    assert_ne!(a.colours, b.colours);
                    assert_ne!(a.name, b.name);
                }
                assert!(a.colours.iter().flatten().all(|c| c.is_finite() && (0.0..=1.0).contains(c)));
            }
        }
        assert_ne!(appearance_sets(HumanKind::Man, 8), appearance_sets(HumanKind::Woman, 8));
    }

    #[test]
    fn patterns_vary_the_texel() {
        let mut set = appearance_sets(HumanKind::Man, 1).remove(0);
        set.pattern = PrintPattern::Stripes { region: TOP, period: 10.0, colour: [1.0, 0.0, 0.0] };
        let a = set.texel(TOP, Vec2::new(0.5, 0.01));
        let b = set.texel(TOP, Vec2::new(0.5, 0.07));
        assert_ne!(a, b);
        // The pattern leaves the other regions alone.
        assert_eq!(set.texel(SKIN, Vec2::new(0.5, 0.01)), set.colours[0]);
        assert_eq!(set.texel(SKIN, Vec2::new(0.5, 0.07)), set.colours[0]);
    }

    #[test]
    fn skin_tones_are_plausible() {
        // Skin: red ≥ green ≥ blue, as in every human skin tone.
        for kind in HumanKind::ALL {
            for s in appearance_sets(kind, 10) {
                let [r, g, b] = s.colours[usize::from(SKIN)];
                assert!(r >= g && g >= b, "{s:?}");
            }
        }
    }
}
