//! The template mix: each human template's share of the people a crowd draws (the street's
//! and the city's variety, book 7.4). A person's template stays a pure function of its id.

/// Most templates a mix holds (body entities store the template as `u16`).
pub const MAX_TEMPLATES: usize = u16::MAX as usize;

/// Why a template mix cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MixError {
    /// An entry is not `NAME` or `NAME=SHARE`.
    #[error("`{0}` is not NAME or NAME=SHARE (e.g. man=2,woman=2,child=1)")]
    Syntax(String),
    /// A name the asset database has no template of.
    #[error("no human template is called `{name}`; there are: {known}")]
    UnknownTemplate {
        /// The name asked for.
        name: String,
        /// The templates there are, comma-separated.
        known: String,
    },
    /// A share that is not a finite number in [0, 1000].
    #[error("the share of `{name}` is {share}: a number from 0 to 1000")]
    Share {
        /// The template's name.
        name: String,
        /// The share given.
        share: String,
    },
    /// Every share is zero, or there are no templates (or more than [`MAX_TEMPLATES`]).
    #[error("a template mix needs 1 to {MAX_TEMPLATES} templates and one share above zero")]
    Empty,
}

/// Fixed-point units of one share: shares are kept as integers so that a person's template
/// is the same on every machine.
const UNIT: f64 = 1e6;

/// Each template's share of the people drawn, as cumulative integer weights. A uniform mix
/// of `n` templates picks `hash % n`, as the crowd always did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TemplateMix {
    /// `cumulative[i]`: the weights of templates `0..=i`; the last is the total (> 0).
    cumulative: Vec<u64>,
}

impl TemplateMix {
    /// Every one of `templates` templates alike (at least one; at most [`MAX_TEMPLATES`]).
    #[must_use]
    pub fn uniform(templates: usize) -> Self {
        Self { cumulative: (1..=templates.clamp(1, MAX_TEMPLATES) as u64).collect() }
    }

    /// The mix of `shares` (one per template, in the asset database's order): each finite,
    /// 0 to 1000, at least one above zero.
    pub fn from_shares(shares: &[f64]) -> Result<Self, MixError> {
        if shares.is_empty() || shares.len() > MAX_TEMPLATES {
            return Err(MixError::Empty);
        }
        let mut total = 0u64;
        let mut cumulative = Vec::with_capacity(shares.len());
        for (i, &s) in shares.iter().enumerate() {
            if !(s.is_finite() && (0.0..=1000.0).contains(&s)) {
                return Err(MixError::Share { name: format!("template {i}"), share: s.to_string() });
            }
            total += (s * UNIT).round() as u64;
            cumulative.push(total);
        }
        if total == 0 {
            return Err(MixError::Empty);
        }
        Ok(Self { cumulative })
    }

    /// Parses `NAME=SHARE,NAME=SHARE,…` (a bare `NAME` is a share of 1) against the
    /// templates `names` (the asset database's order). Templates not named get no people.
    pub fn parse(spec: &str, names: &[&str]) -> Result<Self, MixError> {
        let mut shares = vec![0.0; names.len()];
        for entry in spec.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            let (name, share) = match entry.split_once('=') {
                Some((n, s)) => (n.trim(), Some(s.trim())),
                None => (entry, None),
            };
            if name.is_empty() || name.contains(char::is_whitespace) {
                return Err(MixError::Syntax(entry.to_owned()));
            }
            let i = names
                .iter()
                .position(|n| *n == name)
                .ok_or_else(|| MixError::UnknownTemplate { name: name.to_owned(), known: names.join(", ") })?;
            let value = match share {
                None => 1.0,
                Some(s) => s
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && (0.0..=1000.0).contains(v))
                    .ok_or_else(|| MixError::Share { name: name.to_owned(), share: s.to_owned() })?,
            };
            shares[i] = value;
        }
        Self::from_shares(&shares)
    }

    /// Number of templates the mix spans.
    #[must_use]
    pub fn len(&self) -> usize {
        self.cumulative.len()
    }

    /// Whether the mix spans no template (never: a mix has at least one).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.cumulative.is_empty()
    }

    /// The template of a person whose looks hash to `h`: template `i` with probability
    /// share `i` / total over uniformly distributed hashes.
    #[must_use]
    pub fn pick(&self, h: u64) -> u16 {
        let total = *self.cumulative.last().expect("a mix has a template");
        let x = h % total;
        self.cumulative.partition_point(|&c| c <= x) as u16
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAMES: [&str; 4] = ["man", "woman", "child", "dancer"];

    #[test]
    fn a_uniform_mix_picks_what_the_crowd_always_picked() {
        let mix = TemplateMix::uniform(3);
        for h in [0u64, 1, 2, 3, 7, u64::MAX, 0x9e37_79b9_7f4a_7c15] {
            assert_eq!(u64::from(mix.pick(h)), h % 3);
        }
        assert_eq!(TemplateMix::uniform(0).len(), 1);
    }

    #[test]
    fn shares_are_kept_over_many_people() {
        let mix = TemplateMix::parse("man=2, woman=2,dancer=4", &NAMES).unwrap();
        let mut counts = [0u32; 4];
        // SplitMix64, written here, as the hashes (the crowd's own hash is not used).
        let mut s = 1u64;
        for _ in 0..80_000 {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            counts[usize::from(mix.pick(z ^ (z >> 31)))] += 1;
        }
        let share = |i: usize| f64::from(counts[i]) / 80_000.0;
        assert!((share(0) - 0.25).abs() < 0.01, "{counts:?}");
        assert!((share(1) - 0.25).abs() < 0.01, "{counts:?}");
        assert_eq!(counts[2], 0, "a template not named gets nobody");
        assert!((share(3) - 0.5).abs() < 0.01, "{counts:?}");
    }

    #[test]
    fn bad_mixes_are_refused_by_name() {
        let err = |s: &str| TemplateMix::parse(s, &NAMES).unwrap_err().to_string();
        assert!(err("man=2,robot=1").contains("no human template is called `robot`; there are: man, woman"));
        assert!(err("man=-1").contains("share of `man` is -1"));
        assert!(err("man=NaN").contains("share of `man` is NaN"));
        assert!(err("man=1e9").contains("0 to 1000"));
        assert!(err("=2").contains("is not NAME"));
        assert!(err("man=0").contains("one share above zero"));
        assert!(err("").contains("one share above zero"));
        assert_eq!(TemplateMix::parse("child", &NAMES).unwrap().pick(12345), 2);
    }
}
