//! Data files are checked at load: a field the file's type does not have (a typo) is refused
//! with `FILE:LINE:COLUMN:` and the field's name, rather than silently falling back to a
//! default; a pattern's crossing speeds must lie within the walkers' limits. Each case starts
//! from a shipped file, so the shipped one is checked to load as well.

use std::path::Path;

use crowdpatch::limits::WalkerLimits;
use crowdpatch::template::DataSet;
use crowdpatch::world::StreetRecipe;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A copy of the shipped `patterns/` and `templates/` (the `.ron` files) in a new folder.
fn shipped_data() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for sub in ["patterns", "templates"] {
        std::fs::create_dir(dir.path().join(sub)).unwrap();
        for e in std::fs::read_dir(root().join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ron") {
                std::fs::copy(&p, dir.path().join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    dir
}

/// Replaces the one occurrence of `from` in `path` by `to`; returns the shipped text.
fn edit(path: &Path, from: &str, to: &str) -> String {
    let shipped = std::fs::read_to_string(path).unwrap();
    assert_eq!(shipped.matches(from).count(), 1, "`{from}` once in {}", path.display());
    std::fs::write(path, shipped.replacen(from, to, 1)).unwrap();
    shipped
}

/// Replaces `from` by `to` in `path` (see [`edit`]); returns the shipped text and the 1-based
/// line and column at which `field`, within `to`, now starts.
fn misspell(path: &Path, from: &str, to: &str, field: &str) -> (String, usize, usize) {
    let shipped = edit(path, from, to);
    let at = shipped.find(from).unwrap() + to.find(field).unwrap();
    let before = &shipped.replacen(from, to, 1)[..at];
    let line = before.matches('\n').count() + 1;
    let column = before.chars().rev().take_while(|&c| c != '\n').count() + 1;
    (shipped, line, column)
}

/// `error` is `PATH:LINE:COLUMN: …` at the unknown field `field`, names it, and lists the
/// expected field `expected`.
fn assert_unknown_field(error: &str, path: &Path, (line, column): (usize, usize), field: &str, expected: &str) {
    let place = format!("{}:{line}:{column}: ", path.display());
    assert!(error.starts_with(&place), "expected `{place}` first: {error}");
    assert!(error.contains(&format!("`{field}`")), "names the field `{field}`: {error}");
    assert!(error.contains(&format!("`{expected}`")), "lists the expected `{expected}`: {error}");
}

#[test]
fn a_misspelt_field_in_a_pattern_template_or_the_catalogue_is_refused_with_its_place() {
    let dir = shipped_data();
    DataSet::load_dir(dir.path()).expect("the shipped data loads");
    // (file, shipped text, misspelt text, unknown field, an expected field)
    let cases = [
        // The case: the margin fell back to 1.2 m and the bake blamed the edge length.
        ("patterns/door.ron", "end_margin: 0.3", "end_margn: 0.3", "end_margn", "end_margin"),
        // Inside a pattern kind (an enum's struct variant).
        ("patterns/street_random.ron", "Random(per_side: 3)", "Random(per_sid: 9, per_side: 3)", "per_sid", "per_side"),
        (
            "patterns/door.ron",
            "(span: (from: 0.0, to: 1.0), toward: Left, count: 1)",
            "(span: (from: 0.0, to: 1.0, too: 0.5), toward: Left, count: 1)",
            "too",
            "to",
        ),
        (
            "templates/street.ron",
            "description: \"8 m street patch",
            "descripton: \"8 m street patch",
            "descripton",
            "description",
        ),
        (
            "templates/street.ron",
            "patterns: [\"street_sparse\"]),",
            "patterns: [\"street_sparse\"], reverse: Some(true)),",
            "reverse",
            "reversed",
        ),
        (
            "templates/street.ron",
            "(object: \"lamp\", count: (0, 2))",
            "(object: \"lamp\", count: (0, 2), cout: (5, 5))",
            "cout",
            "count",
        ),
        (
            "templates/catalogue.ron",
            "(name: \"lamp\", footprint: Circle(radius: 0.15))",
            "(name: \"lamp\", footprint: Circle(radius: 0.15, radus: 3.0))",
            "radus",
            "radius",
        ),
        (
            "templates/catalogue.ron",
            "Idle(radius: 0.3, sway: 0.05)",
            "Idle(radius: 0.3, sway: 0.05, swey: 1.0)",
            "swey",
            "sway",
        ),
        (
            "templates/catalogue.ron",
            "(name: \"bin\", footprint: Circle(radius: 0.25))",
            "(name: \"bin\", footprint: Circle(radius: 0.25), heigth: 1.0)",
            "heigth",
            "footprint",
        ),
    ];
    for (file, from, to, field, expected) in cases {
        let path = dir.path().join(file);
        let (shipped, line, column) = misspell(&path, from, to, field);
        let e = DataSet::load_dir(dir.path()).expect_err(to).to_string();
        assert_unknown_field(&e, &path, (line, column), field, expected);
        std::fs::write(&path, shipped).unwrap();
    }
}

#[test]
fn a_misspelt_field_in_a_street_recipe_is_refused_with_its_place() {
    let data = DataSet::embedded().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("street.ron");
    std::fs::copy(root().join("templates/worlds/endless_street.ron"), &path).unwrap();
    StreetRecipe::load(&path, &data).expect("the shipped recipe loads");
    let cases = [
        // Dropped today: the south buildings would face the wrong way.
        (
            "(name: \"south buildings\", half_turn: true",
            "(name: \"south buildings\", half_tun: true",
            "half_tun",
            "half_turn",
        ),
        ("description:", "descriptin:", "descriptin", "description"),
        ("change:", "chance:", "chance", "change"),
    ];
    for (from, to, field, expected) in cases {
        let (shipped, line, column) = misspell(&path, from, to, field);
        let e = StreetRecipe::load(&path, &data).expect_err(to).to_string();
        assert_unknown_field(&e, &path, (line, column), field, expected);
        std::fs::write(&path, shipped).unwrap();
    }
}

#[test]
fn a_pattern_speed_outside_the_walkers_limits_is_refused_at_load() {
    let limits = WalkerLimits::default();
    let dir = shipped_data();
    let path = dir.path().join("patterns/street_random.ron");
    for speed in [format!("({}, {})", 1.1, limits.v_max + 0.5), format!("({}, {})", limits.v_min - 0.2, 1.5)] {
        let shipped = edit(&path, "speed: (1.1, 1.5)", &format!("speed: {speed}"));
        let e = DataSet::load_dir(dir.path()).expect_err(&speed).to_string();
        assert!(e.starts_with(&format!("{}: ", path.display())), "names the file: {e}");
        assert!(e.contains(&format!("field `speed` = {speed}")), "names the field and the value: {e}");
        assert!(
            e.contains(&format!("{} ≤ low ≤ high ≤ {}", limits.v_min, limits.v_max)) && e.contains("v_max"),
            "names the limit: {e}"
        );
        std::fs::write(&path, shipped).unwrap();
    }
    // At the limits themselves the pattern loads.
    edit(&path, "speed: (1.1, 1.5)", &format!("speed: ({}, {})", limits.v_min, limits.v_max));
    DataSet::load_dir(dir.path()).expect("speeds at the walkers' limits load");
}

#[cfg(feature = "render")]
mod render_files {
    use std::path::PathBuf;

    use super::*;
    use crowdpatch::app::FlyScript;
    use crowdpatch::app::ViewerSettings;
    use crowdpatch::render::SceneDesc;

    #[test]
    fn a_misspelt_field_in_a_scene_is_refused_with_its_place() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scene.ron");
        std::fs::copy(root().join("templates/scenes/three_lods.ron"), &path).unwrap();
        SceneDesc::load(&path).expect("the shipped scene loads");
        let cases = [
            ("fov_y_deg: 55.0", "fov_y_degree: 55.0", "fov_y_degree", "fov_y_deg"),
            ("samples: 8,", "sample: 8,", "sample", "samples"),
            ("lighting: (to_sun:", "lighting: (to_sunn:", "to_sunn", "to_sun"),
            ("time: 2.0,", "tme: 2.0,", "tme", "time"),
        ];
        for (from, to, field, expected) in cases {
            let (shipped, line, column) = misspell(&path, from, to, field);
            let e = SceneDesc::load(&path).expect_err(to).to_string();
            assert_unknown_field(&e, &path, (line, column), field, expected);
            std::fs::write(&path, shipped).unwrap();
        }
    }

    #[test]
    fn a_misspelt_field_in_the_viewer_settings_is_refused_with_its_place() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("viewer.ron");
        ViewerSettings::default().save(&path).unwrap();
        assert_eq!(ViewerSettings::load(&path).unwrap(), Some(ViewerSettings::default()));
        for (from, to, field, expected) in [
            ("view_distance:", "view_distnce:", "view_distnce", "view_distance"),
            ("samples:", "smaples:", "smaples", "samples"),
        ] {
            let (shipped, line, column) = misspell(&path, from, to, field);
            let e = ViewerSettings::load(&path).expect_err(to).to_string();
            assert_unknown_field(&e, &path, (line, column), field, expected);
            std::fs::write(&path, shipped).unwrap();
        }
    }

    #[test]
    fn a_misspelt_field_in_a_fly_through_script_is_refused_with_its_place() {
        let dir = tempfile::tempdir().unwrap();
        let mut scripts: Vec<PathBuf> = std::fs::read_dir(root().join("templates/scripts"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "ron"))
            .collect();
        scripts.sort();
        assert!(!scripts.is_empty());
        for p in &scripts {
            FlyScript::load(p).unwrap_or_else(|e| panic!("the shipped script loads: {e}"));
        }
        let path = dir.path().join("fly.ron");
        std::fs::copy(root().join("templates/scripts/fly_street_30ms.ron"), &path).unwrap();
        for (from, to, field, expected) in [
            // Dropped today: the run would go in real time, not at a fixed step.
            ("fixed_step: None", "fixed_stepp: Some(0.1)", "fixed_stepp", "fixed_step"),
            ("(t: 0.0, eye:", "(t: 0.0, eyes: (1.0, 1.0, 1.0), eye:", "eyes", "eye"),
        ] {
            let (shipped, line, column) = misspell(&path, from, to, field);
            let e = FlyScript::load(&path).expect_err(to).to_string();
            assert_unknown_field(&e, &path, (line, column), field, expected);
            std::fs::write(&path, shipped).unwrap();
        }
    }
}
