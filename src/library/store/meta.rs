//! The meta rows: what a library was baked from ([`LibraryMeta`]), read back and
//! range-checked on open.

use std::collections::BTreeMap;
use std::path::Path;

use rusqlite::Connection;

use super::checksum::meta_checksum;
use super::error::{LibraryError, sql_error};
use super::schema::{META_CHECKSUM, META_KEYS, META_SHARD};
use crate::library::shard::Shard;
use crate::limits::{PERIOD_MAX, PERIOD_MIN};
use crate::patch::GenerationConfig;

/// What a library was baked from; the same for every patch in it.
#[derive(Clone, Debug, PartialEq)]
pub struct LibraryMeta {
    /// Name of the template every patch is generated from: not empty, no `|`, no control character.
    pub template: String,
    /// The bake's seed: patch id `i` is drawn from [`mix`](crate::library::mix)`(seed, i)`.
    pub seed: u64,
    /// Period π of every pattern and patch, seconds, in [`PERIOD_MIN`]..=[`PERIOD_MAX`].
    pub period: f64,
    /// The generation settings every patch was made with (stored as JSON).
    pub config: GenerationConfig,
    /// `Some` for one shard of a bake spread over machines (`bake --shard I/N`): the file
    /// holds only that shard's ids, and only [`crate::library::merge`] turns shards into a library.
    pub shard: Option<Shard>,
}

impl LibraryMeta {
    /// The meta rows as stored. Comparing these texts (not the parsed values) is exact: a
    /// float that survives a JSON round trip one ULP off still compares by what is written.
    pub(super) fn rows(&self) -> Vec<(&'static str, String)> {
        let config =
            serde_json::to_string(&self.config).expect("GenerationConfig is plain numbers and always serializes");
        let mut rows = vec![
            ("template", self.template.clone()),
            ("seed", self.seed.to_string()),
            // `Display` of f64 is the shortest text that parses back to the same value.
            ("period", self.period.to_string()),
            ("config", config),
        ];
        rows.extend(self.shard.map(|s| (META_SHARD, s.to_meta())));
        rows
    }

    /// The first setting in which `self` differs from `other`, said as "the library was baked
    /// with KEY A, not B" (a whole bake's shard reads "none"); `None` if they agree.
    #[must_use]
    pub fn differs_from(&self, other: &LibraryMeta) -> Option<String> {
        let (have, want) = (self.rows(), other.rows());
        let value = |rows: &[(&str, String)], key: &str| {
            rows.iter().find(|(k, _)| *k == key).map_or_else(|| "none".to_string(), |(_, v)| v.clone())
        };
        META_KEYS.iter().chain([&META_SHARD]).find_map(|key| {
            let (a, b) = (value(&have, key), value(&want, key));
            (a != b).then(|| format!("the library was baked with {key} {a}, not {b}"))
        })
    }
}

/// Reads, parses and range-checks the meta rows, then (`checked`: schema 2 on) their
/// checksum; any missing, unparsable or out-of-range one means a damaged file.
pub(super) fn read_meta(conn: &Connection, path: &Path, checked: bool) -> Result<LibraryMeta, LibraryError> {
    let err = |e| sql_error(path, e);
    let mut stmt = conn.prepare("SELECT key, value FROM meta").map_err(err)?;
    let rows: BTreeMap<String, String> =
        stmt.query_map([], |r| Ok((r.get(0)?, r.get(1)?))).map_err(err)?.collect::<Result<_, _>>().map_err(err)?;
    let corrupt = |why: String| LibraryError::Corrupt { path: path.to_owned(), why };
    if let Some(missing) = META_KEYS.iter().find(|k| !rows.contains_key(**k)) {
        return Err(corrupt(format!("meta key `{missing}` is missing")));
    }
    let bad = |key: &str, e: &dyn std::fmt::Display| {
        corrupt(format!("meta `{key}` = `{}` does not parse: {e}", crate::text::one_line(&rows[key])))
    };
    let meta = LibraryMeta {
        template: rows["template"].clone(),
        seed: rows["seed"].parse().map_err(|e| bad("seed", &e))?,
        period: rows["period"].parse().map_err(|e| bad("period", &e))?,
        config: serde_json::from_str(&rows["config"]).map_err(|e| bad("config", &e))?,
        shard: match rows.get(META_SHARD) {
            None => None,
            Some(text) => Some(Shard::from_meta(text).ok_or_else(|| bad(META_SHARD, &"not `I/N of COUNT`"))?),
        },
    };
    // Values that parse but could never have been baked: a library is refused here rather
    // than exported or played with them.
    let out_of_range = |key: &str, why: &str| {
        corrupt(format!("meta `{key}` = `{}` is out of range: {why}", crate::text::one_line(&rows[key])))
    };
    if meta.template.is_empty() || meta.template.contains('|') || meta.template.chars().any(char::is_control) {
        return Err(out_of_range("template", "a template name is not empty and holds no `|` and no control character"));
    }
    check_period(meta.period).map_err(|why| out_of_range("period", &why))?;
    check_config(&meta.config, meta.period).map_err(|why| out_of_range("config", &why))?;
    if checked {
        let Some(stored) = rows.get(META_CHECKSUM) else {
            return Err(corrupt(format!("meta key `{META_CHECKSUM}` is missing")));
        };
        let shard = rows.get(META_SHARD).map(|v| (META_SHARD, v.as_str()));
        let computed = meta_checksum(META_KEYS.iter().map(|k| (*k, rows[*k].as_str())).chain(shard));
        if stored.parse::<u32>() != Ok(computed) {
            return Err(corrupt(format!(
                "meta `{META_CHECKSUM}` = `{stored}` does not match the meta rows ({computed}): a meta value was changed"
            )));
        }
    }
    Ok(meta)
}

/// The period range every library is baked in: the command line's [`PERIOD_MIN`] to
/// [`PERIOD_MAX`] seconds.
pub(in crate::library) fn check_period(period: f64) -> Result<(), String> {
    if period.is_finite() && (PERIOD_MIN..=PERIOD_MAX).contains(&period) {
        Ok(())
    } else {
        Err(format!("the period must be in [{PERIOD_MIN}, {PERIOD_MAX}] s"))
    }
}

/// Everything generation needs of `config` at `period`: [`GenerationConfig::validate_for`]
/// (limits, step, hold, grid) plus what it leaves out — a preferred speed between the slowest
/// and fastest, and at least one attempt and one iteration.
pub(in crate::library) fn check_config(config: &GenerationConfig, period: f64) -> Result<(), String> {
    config.validate_for(period)?;
    let l = &config.limits;
    if !(l.v_pref.is_finite() && l.v_min <= l.v_pref && l.v_pref <= l.v_max) {
        return Err(format!("preferred speed {} m/s must be within [v_min {}, v_max {}]", l.v_pref, l.v_min, l.v_max));
    }
    if config.attempts == 0 || config.max_iterations == 0 {
        return Err(format!(
            "attempts {} and max_iterations {} must be at least 1",
            config.attempts, config.max_iterations
        ));
    }
    Ok(())
}
