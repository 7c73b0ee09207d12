//! The asset database's report: the book's Table 7.1 (storage and frequency per
//! representation) measured on the data, LOD sizes, file size and load time.

use serde::Serialize;

use super::table::{markdown_table, markdown_table_aligned};
use crate::crowd::assets::{AssetDb, Origin, rigid_lod};

/// Storage of one second of animation of one representation (the book's Table 7.1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RepresentationStorage {
    /// `deformable (skeletal)`, `rigid` or `impostor`.
    pub representation: String,
    /// Animations over all templates.
    pub animations: usize,
    /// Seconds of animation they hold.
    pub seconds: f64,
    /// Keyframes per second.
    pub frequency_hz: f64,
    /// MB (10⁶ bytes) per second of animation in the database (postcard blobs, measured).
    pub db_mb_per_s: f64,
    /// MB per second of animation where it is used at run time (see `location`).
    pub memory_mb_per_s: f64,
    /// Where the animation lives at run time and in what form (CPU → GPU buffer, GPU vertex
    /// buffers, GPU texture atlases).
    pub location: String,
}

/// Triangles and vertices of one LOD of one template.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LodSize {
    /// Name of the human template.
    pub template: String,
    /// Level of detail, 0 = finest.
    pub lod: usize,
    /// Triangles of that LOD's mesh.
    pub triangles: usize,
    /// Vertices of that LOD's mesh.
    pub vertices: usize,
}

/// What the asset database holds and costs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AssetsReport {
    /// Table 7.1's rows: deformable (skeletal), rigid and impostor, in that order.
    pub representations: Vec<RepresentationStorage>,
    /// Every LOD of every human template, template by template, finest first.
    pub lods: Vec<LodSize>,
    /// Human templates in the database.
    pub templates: usize,
    /// Motion kits: one per skeletal animation type.
    pub motion_kits: usize,
    /// Per template: skeletal, rigid and impostor animations.
    pub animations_per_template: [usize; 3],
    /// Accessory meshes in the database.
    pub accessories: usize,
    /// The LOD rigid animations pre-deform: the coarsest of the first template.
    pub rigid_lod: usize,
    /// Points of view of an impostor keyframe: azimuths × elevations.
    pub impostor_views: u32,
    /// Size of one impostor map (normal or UV) of one keyframe, texels, width × height.
    pub impostor_atlas: (u32, u32),
    /// Size of the database file, bytes (0 when it cannot be read).
    pub db_bytes: u64,
    /// Seconds to read and decode the whole file (None when it was just built).
    pub load_seconds: Option<f64>,
    /// Seconds to generate and write the file (None when it was opened as it was).
    pub build_seconds: Option<f64>,
    /// Whether the file was opened as it was, or built or rebuilt (and why).
    pub origin: Origin,
}

fn per_second(bytes: u64, seconds: f64) -> f64 {
    if seconds > 0.0 { bytes as f64 / seconds / 1e6 } else { 0.0 }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}

/// The report of `db`: Table 7.1 measured on our data, LOD sizes, file size, load time.
#[must_use]
pub fn assets_report(db: &AssetDb) -> AssetsReport {
    let a = &db.assets;
    let (mut sk, mut ri, mut im) = ([0_u64; 2], [0_u64; 2], [0_u64; 2]);
    let (mut sk_t, mut ri_t, mut im_t) = (0.0_f64, 0.0_f64, 0.0_f64);
    let (mut sk_k, mut ri_k, mut im_k) = (0_u64, 0_u64, 0_u64);
    let mut counts = (0, 0, 0);
    for t in &a.templates {
        for c in &t.skeletal {
            sk[0] += postcard::to_stdvec(c).map_or(0, |b| b.len() as u64);
            // At run time a keyframe is two vec4 per joint (quaternion, translation).
            sk[1] += (c.keyframes.len() * c.keyframes.first().map_or(0, |k| k.rotations.len()) * 32) as u64;
            sk_t += f64::from(c.span());
            sk_k += c.keyframes.len().saturating_sub(1) as u64;
        }
        for r in &t.rigid {
            ri[0] += postcard::to_stdvec(r).map_or(0, |b| b.len() as u64);
            // Pre-deformed vertex buffers: position and normal, 3 × f32 each.
            ri[1] += r.frames.iter().map(|(p, n)| ((p.len() + n.len()) * 12) as u64).sum::<u64>();
            let intervals = r.frames.len().saturating_sub(1);
            ri_t += ratio(intervals as f64, f64::from(r.frequency));
            ri_k += intervals as u64;
        }
        for i in &t.impostor {
            im[0] += postcard::to_stdvec(i).map_or(0, |b| b.len() as u64);
            im[1] += i.atlas_bytes();
            im_t += ratio(i.keyframes.len() as f64, f64::from(i.frequency));
            im_k += i.keyframes.len() as u64;
        }
        counts.0 += t.skeletal.len();
        counts.1 += t.rigid.len();
        counts.2 += t.impostor.len();
    }
    let row = |name: &str, n: usize, bytes: [u64; 2], secs: f64, keys: u64, location: &str| RepresentationStorage {
        representation: name.into(),
        animations: n,
        seconds: secs,
        frequency_hz: ratio(keys as f64, secs),
        db_mb_per_s: per_second(bytes[0], secs),
        memory_mb_per_s: per_second(bytes[1], secs),
        location: location.into(),
    };
    let joints = a.templates.first().map_or(0, |t| t.template.skeleton.len());
    let (aw, ah) = a.impostor_layout.atlas_size();
    let representations = vec![
        row(
            "deformable (skeletal)",
            counts.0,
            sk,
            sk_t,
            sk_k,
            &format!("CPU → GPU storage buffer: {joints} joints × 2 vec4 per keyframe"),
        ),
        row(
            "rigid",
            counts.1,
            ri,
            ri_t,
            ri_k,
            &format!(
                "GPU: pre-deformed vertex buffers (LOD {}, position + normal)",
                a.templates.first().map_or(0, |t| rigid_lod(&t.template))
            ),
        ),
        row(
            "impostor",
            counts.2,
            im,
            im_t,
            im_k,
            &format!(
                "GPU textures: normal RGB8 + UV RG8 atlases, {aw}×{ah} each per keyframe ({} views); the database holds only keyframe indices",
                a.impostor_layout.views()
            ),
        ),
    ];
    let lods = a
        .templates
        .iter()
        .flat_map(|t| {
            t.template.lods.iter().enumerate().map(|(lod, m)| LodSize {
                template: t.template.name.clone(),
                lod,
                triangles: m.triangle_count(),
                vertices: m.positions.len(),
            })
        })
        .collect();
    let first = a.templates.first();
    AssetsReport {
        representations,
        lods,
        templates: a.templates.len(),
        motion_kits: a.kits.kits().len(),
        animations_per_template: first.map_or([0; 3], |t| [t.skeletal.len(), t.rigid.len(), t.impostor.len()]),
        accessories: a.accessories.len(),
        rigid_lod: first.map_or(0, |t| rigid_lod(&t.template)),
        impostor_views: a.impostor_layout.views(),
        impostor_atlas: (aw, ah),
        db_bytes: std::fs::metadata(&db.path).map_or(0, |m| m.len()),
        load_seconds: (db.origin == Origin::Opened).then_some(db.load_seconds),
        build_seconds: (db.origin != Origin::Opened).then_some(db.build_seconds),
        origin: db.origin.clone(),
    }
}

/// The report as Markdown.
#[must_use]
pub fn assets_markdown(r: &AssetsReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "## Animation storage (book Table 7.1, measured)\n");
    let header = [
        "representation",
        "animations",
        "seconds",
        "frequency [Hz]",
        "database [MB/s]",
        "memory [MB/s]",
        "memory location",
    ];
    let rows = r.representations.iter().map(|x| {
        vec![
            x.representation.clone(),
            x.animations.to_string(),
            format!("{:.1}", x.seconds),
            format!("{:.1}", x.frequency_hz),
            format!("{:.4}", x.db_mb_per_s),
            format!("{:.4}", x.memory_mb_per_s),
            x.location.clone(),
        ]
    });
    s.push_str(&markdown_table_aligned(&header, &[false, true, true, true, true, true, false], rows));
    let _ = writeln!(
        s,
        "\nBook: deformable ~0.03 MB/s at 25 Hz (CPU), rigid ~0.3 MB/s at 20 Hz (GPU), impostor ~15 MB/s at 10 Hz (GPU).\n"
    );
    let _ = writeln!(s, "## Meshes\n");
    let rows = r
        .lods
        .iter()
        .map(|l| vec![l.template.clone(), l.lod.to_string(), l.triangles.to_string(), l.vertices.to_string()]);
    s.push_str(&markdown_table(&["template", "LOD", "triangles", "vertices"], 1, rows));
    let _ = writeln!(s, "\n## Database\n");
    let _ = writeln!(
        s,
        "{} templates, {} motion kits, per template {} skeletal / {} rigid / {} impostor animations, {} accessories; rigid LOD {}, impostor {} views in {}×{} atlases.\n",
        r.templates,
        r.motion_kits,
        r.animations_per_template[0],
        r.animations_per_template[1],
        r.animations_per_template[2],
        r.accessories,
        r.rigid_lod,
        r.impostor_views,
        r.impostor_atlas.0,
        r.impostor_atlas.1
    );
    let _ = writeln!(s, "File: {:.2} MB ({:?}).", r.db_bytes as f64 / 1e6, r.origin);
    if let Some(t) = r.load_seconds {
        let _ = writeln!(s, "Load (read + decode + validate): {:.3} s.", t);
    }
    if let Some(t) = r.build_seconds {
        let _ = writeln!(s, "Build (generate + write): {:.2} s.", t);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::assets::test_templates;
    use crate::crowd::assets::{small_assets, write_atomic};

    /// The whole default database: built, reopened, measured. Run in release:
    /// `cargo test --release --no-default-features --lib crowd::assets::db -- --ignored --nocapture`.
    #[test]
    #[ignore = "builds the full default database; run in release to measure"]
    fn default_database_report() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        let built = AssetDb::open_or_build(&path).unwrap();
        println!("{}", assets_markdown(&assets_report(&built)));
        let db = AssetDb::open(&path).unwrap();
        let report = assets_report(&db);
        println!("{}", assets_markdown(&report));
        println!("{}", serde_json::to_string_pretty(&report).unwrap());
        assert_eq!(db.assets, built.assets);
        assert!(report.load_seconds.unwrap() < 1.0, "{:?}", report.load_seconds);
    }

    #[test]
    fn report_measures_the_small_database() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        write_atomic(&path, small_assets()).unwrap();
        let db = AssetDb::open(&path).unwrap();
        let r = assets_report(&db);
        let [sk, ri, im] = [&r.representations[0], &r.representations[1], &r.representations[2]];
        // Each step down the hierarchy costs more memory per second (book 7.2).
        assert!(sk.memory_mb_per_s < ri.memory_mb_per_s && ri.memory_mb_per_s < im.memory_mb_per_s, "{r:?}");
        assert!(sk.frequency_hz > ri.frequency_hz && ri.frequency_hz > im.frequency_hz, "{r:?}");
        assert!((im.frequency_hz - 10.0).abs() < 1.5, "{}", im.frequency_hz);
        assert!(r.representations.iter().all(|x| x.db_mb_per_s.is_finite() && x.db_mb_per_s > 0.0));
        assert_eq!(r.lods.len(), 3 * test_templates()[0].lods.len());
        assert!(r.db_bytes > 0 && r.load_seconds.is_some());
        let md = assets_markdown(&r);
        assert!(md.contains("| rigid |") && md.contains("Table 7.1"), "{md}");
    }
}
