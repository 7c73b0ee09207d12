use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use super::catalogue::Catalogue;
use super::template::PatchTemplate;
use crate::pattern::PatternSpec;

/// A data file that could not be read or understood: where, and what to do.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file or folder could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The file is not valid RON for its type (a misspelt or unknown field included).
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// Line of the error, from 1.
        line: usize,
        /// Column of the error, from 1.
        column: usize,
        /// What is wrong, with a hint on what to do.
        message: String,
    },
    /// The file parses but its content is refused: a number out of range, a name defined twice, a
    /// reference to an unknown pattern or object.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// How far from its origin a template's polygon, fixed obstacles and portals may reach, metres.
pub const MAX_TEMPLATE_COORDINATE: f32 = 1000.0;

/// Everything a patch needs from data files: pattern specs, templates and the catalogue.
#[derive(Clone, Debug, Default)]
pub struct DataSet {
    /// Pattern specs by name.
    pub patterns: BTreeMap<String, PatternSpec>,
    /// Patch templates by name.
    pub templates: BTreeMap<String, PatchTemplate>,
    /// The object catalogue (empty when no `catalogue.ron` was loaded).
    pub catalogue: Catalogue,
}

/// The files shipped in `patterns/` and `templates/`, embedded so the binary needs no set-up.
const EMBEDDED: &[(&str, &str)] = &[
    ("patterns/empty.ron", include_str!("../../patterns/empty.ron")),
    ("patterns/street_random.ron", include_str!("../../patterns/street_random.ron")),
    ("patterns/street_sparse.ron", include_str!("../../patterns/street_sparse.ron")),
    ("patterns/street_trickle.ron", include_str!("../../patterns/street_trickle.ron")),
    ("patterns/street_dense.ron", include_str!("../../patterns/street_dense.ron")),
    ("patterns/lanes_two_way.ron", include_str!("../../patterns/lanes_two_way.ron")),
    ("patterns/sidewalk_lanes.ron", include_str!("../../patterns/sidewalk_lanes.ron")),
    ("patterns/door.ron", include_str!("../../patterns/door.ron")),
    ("patterns/one_way_left.ron", include_str!("../../patterns/one_way_left.ron")),
    ("patterns/one_way_right.ron", include_str!("../../patterns/one_way_right.ron")),
    ("patterns/zebra_crossing.ron", include_str!("../../patterns/zebra_crossing.ron")),
    ("patterns/plaza_random.ron", include_str!("../../patterns/plaza_random.ron")),
    ("templates/catalogue.ron", include_str!("../../templates/catalogue.ron")),
    ("templates/street.ron", include_str!("../../templates/street.ron")),
    ("templates/street_dense.ron", include_str!("../../templates/street_dense.ron")),
    ("templates/crossing.ron", include_str!("../../templates/crossing.ron")),
    ("templates/building.ron", include_str!("../../templates/building.ron")),
    ("templates/plaza.ron", include_str!("../../templates/plaza.ron")),
    ("templates/pocket_park.ron", include_str!("../../templates/pocket_park.ron")),
    ("templates/city_cell.ron", include_str!("../../templates/city_cell.ron")),
];

fn parse<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, LoadError> {
    crate::ron_file::parse(path, text, "fix the file, or see the shipped files in patterns/ and templates/")
        .map_err(Into::into)
}

impl From<crate::ron_file::RonFileError> for LoadError {
    fn from(e: crate::ron_file::RonFileError) -> Self {
        use crate::ron_file::RonFileError as E;
        match e {
            E::Io { path, source } => Self::Io { path, source },
            E::Syntax { path, line, column, message, hint } => {
                Self::Syntax { path, line, column, message: format!("{message} ({hint})") }
            }
        }
    }
}

impl DataSet {
    /// The data embedded in the binary (the repository's `patterns/` and `templates/`).
    pub fn embedded() -> Result<Self, LoadError> {
        Self::from_files(EMBEDDED.iter().map(|(p, t)| (PathBuf::from(p), (*t).to_owned())))
    }

    /// Names of the embedded files, relative to the repository root.
    #[must_use]
    pub fn embedded_names() -> Vec<&'static str> {
        EMBEDDED.iter().map(|(p, _)| *p).collect()
    }

    /// Loads `DIR/patterns/*.ron`, `DIR/templates/*.ron` and `DIR/templates/catalogue.ron`.
    pub fn load_dir(dir: &Path) -> Result<Self, LoadError> {
        let mut files = Vec::new();
        for sub in ["patterns", "templates"] {
            let folder = dir.join(sub);
            let entries =
                std::fs::read_dir(&folder).map_err(|source| LoadError::Io { path: folder.clone(), source })?;
            let mut paths: Vec<PathBuf> = entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "ron"))
                .collect();
            paths.sort();
            for path in paths {
                let text =
                    std::fs::read_to_string(&path).map_err(|source| LoadError::Io { path: path.clone(), source })?;
                files.push((path, text));
            }
        }
        Self::from_files(files)
    }

    fn from_files(files: impl IntoIterator<Item = (PathBuf, String)>) -> Result<Self, LoadError> {
        let mut set = Self::default();
        let mut template_paths = BTreeMap::new();
        for (path, text) in files {
            let in_patterns = path.parent().and_then(Path::file_name).is_some_and(|n| n == "patterns");
            if in_patterns {
                let spec: PatternSpec = parse(&path, &text)?;
                spec.validate().map_err(|e| LoadError::Invalid { path: path.clone(), message: e.to_string() })?;
                if set.patterns.insert(spec.name.clone(), spec).is_some() {
                    return Err(LoadError::Invalid { path, message: "a pattern of this name is defined twice".into() });
                }
            } else if path.file_name().is_some_and(|n| n == "catalogue.ron") {
                let catalogue: Catalogue = parse(&path, &text)?;
                catalogue.validate().map_err(|message| LoadError::Invalid { path: path.clone(), message })?;
                set.catalogue = catalogue;
            } else {
                let t: PatchTemplate = parse(&path, &text)?;
                template_paths.insert(t.name.clone(), path.clone());
                if set.templates.insert(t.name.clone(), t).is_some() {
                    return Err(LoadError::Invalid {
                        path,
                        message: "a template of this name is defined twice".into(),
                    });
                }
            }
        }
        for (name, t) in &set.templates {
            set.check_template(t)
                .map_err(|message| LoadError::Invalid { path: template_paths[name].clone(), message })?;
        }
        Ok(set)
    }

    /// Cross-file references of a template: patterns, kinds, objects, shape; and the range of
    /// every coordinate (within [`MAX_TEMPLATE_COORDINATE`] m of the origin).
    fn check_template(&self, t: &PatchTemplate) -> Result<(), String> {
        let m = MAX_TEMPLATE_COORDINATE;
        let within = |what: String, points: &[glam::Vec2]| -> Result<(), String> {
            match points.iter().position(|p| !(p.is_finite() && p.x.abs() <= m && p.y.abs() <= m)) {
                None => Ok(()),
                Some(i) => Err(format!(
                    "field `{what}[{i}]` = ({}, {}) is out of range: coordinates must be finite, in [-{m}, {m}] m",
                    points[i].x, points[i].y
                )),
            }
        };
        within("polygon".into(), &t.polygon)?;
        for (k, (kind, points)) in t.fixed.iter().enumerate() {
            within(format!("fixed[{k}] (`{kind}`)"), points)?;
        }
        for (k, p) in t.portals.iter().enumerate() {
            within(format!("portals[{k}].a, b"), &[p.a, p.b])?;
        }
        crate::geom::ConvexPolygon::new(t.polygon.clone()).map_err(|e| format!("polygon: {e}"))?;
        if t.faces.len() != t.polygon.len() {
            return Err(format!("{} face rules for a polygon of {} faces", t.faces.len(), t.polygon.len()));
        }
        for (i, rule) in t.faces.iter().chain(std::iter::once(&t.other_faces)).enumerate() {
            for name in &rule.patterns {
                let spec = self.patterns.get(name).ok_or_else(|| format!("face {i}: unknown pattern `{name}`"))?;
                if !rule.accepts(spec) {
                    return Err(format!("face {i}: pattern `{name}` is of a kind the face does not accept"));
                }
            }
            if rule.patterns.is_empty() {
                return Err(format!("face {i}: the rule lists no pattern to draw from"));
            }
        }
        for p in &t.portals {
            if !self.patterns.contains_key(&p.pattern) {
                return Err(format!("portal: unknown pattern `{}`", p.pattern));
            }
        }
        for p in &t.portals {
            if !(p.a.is_finite() && p.b.is_finite() && p.a.distance(p.b) > 1e-3) {
                return Err("a portal needs two distinct, finite end points".into());
            }
        }
        for (kind, points) in &t.fixed {
            if points.len() < 3 || !points.iter().all(|p| p.is_finite()) {
                return Err(format!("fixed obstacle `{kind}` needs at least 3 finite vertices"));
            }
        }
        for pick in t.statics.iter().chain(&t.endogenous) {
            if !(pick.count.0 <= pick.count.1 && pick.count.1 <= 100) {
                return Err(format!(
                    "`{}`: field `count` = ({}, {}) is out of range: it must be (low, high) with 0 ≤ low ≤ high ≤ 100",
                    pick.object, pick.count.0, pick.count.1
                ));
            }
        }
        for pick in &t.statics {
            if self.catalogue.static_def(&pick.object).is_none() {
                return Err(format!("unknown static object `{}` (see templates/catalogue.ron)", pick.object));
            }
        }
        for pick in &t.endogenous {
            if self.catalogue.endogenous_def(&pick.object).is_none() {
                return Err(format!("unknown endogenous object `{}` (see templates/catalogue.ron)", pick.object));
            }
        }
        Ok(())
    }

    /// The template called `name`, or an error listing the known ones.
    pub fn template(&self, name: &str) -> Result<&PatchTemplate, String> {
        self.templates.get(name).ok_or_else(|| {
            format!(
                "unknown template `{name}`; known: {}",
                self.templates.keys().cloned().collect::<Vec<_>>().join(", ")
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_data_loads_and_matches_the_repository() {
        let set = DataSet::embedded().unwrap();
        assert!(set.patterns.len() >= 10);
        for t in ["street", "crossing", "building", "plaza"] {
            assert!(set.templates.contains_key(t), "{t}");
        }
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let on_disk = DataSet::load_dir(root).unwrap();
        assert_eq!(on_disk.patterns, set.patterns);
        assert_eq!(on_disk.templates, set.templates);
        // Every file on disk is embedded.
        let mut names: Vec<String> = Vec::new();
        for sub in ["patterns", "templates"] {
            for e in std::fs::read_dir(root.join(sub)).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "ron") {
                    names.push(format!("{sub}/{}", p.file_name().unwrap().to_string_lossy()));
                }
            }
        }
        names.sort();
        let mut embedded: Vec<String> = DataSet::embedded_names().iter().map(|s| s.to_string()).collect();
        embedded.sort();
        assert_eq!(names, embedded);
    }

    #[test]
    fn bad_catalogue_numbers_are_reported_with_the_file() {
        let files = vec![(
            PathBuf::from("templates/catalogue.ron"),
            "Catalogue(statics: [], endogenous: [(name: \"dog\", behaviour: Loop(radius: 0.3, size: (2.0, 1.0), laps: (1, 2)))])"
                .to_owned(),
        )];
        let err = DataSet::from_files(files).unwrap_err().to_string();
        assert!(err.starts_with("templates/catalogue.ron: endogenous object `dog`"), "{err}");
    }

    #[test]
    fn syntax_error_names_file_line_and_column() {
        let files =
            vec![(PathBuf::from("patterns/bad.ron"), "PatternSpec(\n  name: \"x\",\n  kind: Nope,\n)".to_owned())];
        let err = DataSet::from_files(files).unwrap_err().to_string();
        assert!(err.starts_with("patterns/bad.ron:3:"), "{err}");
    }
}
