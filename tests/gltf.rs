//! glTF export (`export-gltf --points`): every file checked by the Khronos glTF validator
//! (0 errors), and read back with the `gltf` crate (a reader that shares no code with the
//! writer): each walker's node plays the positions of the CSV trajectory file of the same
//! stretch, is shown exactly on the frames the walker is present, and the ground covers the
//! stretch.

mod common;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

use common::cli::{crowdpatch, s, text};
use gltf::animation::util::ReadOutputs;

/// Where `npm install --prefix DIR gltf-validator` put the validator (scripts/test.sh does).
fn validator() -> PathBuf {
    std::env::var_os("CROWDPATCH_GLTF_VALIDATOR")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/gltf-validator"), PathBuf::from)
}

/// Errors and the first messages the Khronos validator reports for `glb`. Fails (never
/// skips) where the validator or node is missing.
fn validate(glb: &Path) -> (u64, String) {
    let dir = validator();
    assert!(
        dir.join("node_modules/gltf-validator").is_dir(),
        "the Khronos glTF validator is not installed in {}: run `npm install --prefix {} gltf-validator` (scripts/test.sh does)",
        dir.display(),
        dir.display()
    );
    let script = "const v = require('gltf-validator'); const fs = require('fs'); \
        v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[1]))) \
        .then(r => console.log(JSON.stringify({ errors: r.issues.numErrors, messages: r.issues.messages.slice(0, 8) }))) \
        .catch(e => { console.error(String(e)); process.exit(3); });";
    let o = Command::new("node")
        .args(["-e", script, s(glb)])
        .env("NODE_PATH", dir.join("node_modules"))
        .output()
        .expect("node runs (Node.js is needed for the glTF validator)");
    assert!(o.status.success(), "the validator failed on {}: {}", glb.display(), String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).expect("the validator's JSON");
    (report["errors"].as_u64().expect("numErrors"), report["messages"].to_string())
}

/// A walker node's translations and scales, by frame.
type Keys = (Vec<[f32; 3]>, Vec<[f32; 3]>);

/// Each walker node's keyframes, read from the GLB; and the root's translation (the scene's
/// origin).
struct Read {
    origin: [f32; 3],
    times: Vec<f32>,
    walkers: BTreeMap<u64, Keys>,
    ground: ([f32; 3], [f32; 3]),
}

fn read(glb: &Path) -> Read {
    let bytes = std::fs::read(glb).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).expect("a GLB the gltf crate reads");
    let blob = g.blob.clone().expect("a BIN chunk");
    let node_name: HashMap<usize, String> =
        g.nodes().map(|n| (n.index(), n.name().unwrap_or("").to_string())).collect();
    let root = g.nodes().find(|n| n.name() == Some("world")).expect("the world node");
    let origin = root.transform().decomposed().0;
    let ground = g.meshes().find(|m| m.name() == Some("ground")).expect("a ground mesh");
    let bb = ground.primitives().next().unwrap().bounding_box();
    let mut walkers: BTreeMap<u64, Keys> = BTreeMap::new();
    let mut times = Vec::new();
    for anim in g.animations() {
        for ch in anim.channels() {
            let name = &node_name[&ch.target().node().index()];
            let Some(id) = name.strip_prefix("walker ") else { continue };
            let id: u64 = id.parse().unwrap();
            let reader = ch.reader(|_| Some(&blob[..]));
            times = reader.read_inputs().unwrap().collect();
            let entry = walkers.entry(id).or_default();
            match reader.read_outputs().unwrap() {
                ReadOutputs::Translations(t) => entry.0 = t.collect(),
                ReadOutputs::Scales(t) => entry.1 = t.collect(),
                _ => panic!("walker {id}: an unexpected channel"),
            }
        }
    }
    Read { origin, times, walkers, ground: (bb.min, bb.max) }
}

/// (frame, id) → (x, y) of a CSV trajectory file.
fn csv(path: &Path) -> BTreeMap<(u64, u64), (f64, f64)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            ((f[0].parse().unwrap(), f[1].parse().unwrap()), (f[2].parse().unwrap(), f[3].parse().unwrap()))
        })
        .collect()
}

#[test]
fn a_street_glb_plays_the_walkers_of_the_trajectory_file_and_validates() {
    let dir = tempfile::tempdir().unwrap();
    let (glb, rows) = (dir.path().join("street.glb"), dir.path().join("street.csv"));
    let stretch = ["--street", "--from", "0", "--to", "48", "--sample-dt", "0.2", "--seconds", "10"];
    let o = crowdpatch(&[&["export-gltf", "--points"][..], &stretch, &["--out", s(&glb)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let o = crowdpatch(&[&["export-world", "--format", "csv"][..], &stretch, &["--out", s(&rows)]].concat());
    assert!(o.status.success(), "{}", text(&o));

    let (errors, messages) = validate(&glb);
    assert_eq!(errors, 0, "{messages}");

    let r = read(&glb);
    let rows = csv(&rows);
    assert_eq!(r.times.len(), 51, "frames 0..=10 s every 0.2 s");
    for (k, t) in r.times.iter().enumerate() {
        assert!((f64::from(*t) - k as f64 * 0.2).abs() < 1e-5, "frame {k} at {t}");
    }
    let ids: std::collections::BTreeSet<u64> = rows.keys().map(|k| k.1).collect();
    assert_eq!(r.walkers.keys().copied().collect::<std::collections::BTreeSet<_>>(), ids, "one node per walker");
    let mut checked = 0;
    for (id, (translations, scales)) in &r.walkers {
        assert_eq!((translations.len(), scales.len()), (51, 51), "walker {id}");
        for k in 0..51u64 {
            let shown = scales[k as usize] == [1.0; 3];
            match rows.get(&(k, *id)) {
                Some(&(x, y)) => {
                    assert!(shown, "walker {id} present at frame {k} but hidden");
                    let p = translations[k as usize];
                    // glTF is Y-up: world (x, y) = (X, −Z) + the root's translation.
                    let (gx, gy) = (f64::from(p[0] + r.origin[0]), -f64::from(p[2] + r.origin[2]));
                    assert!(
                        (gx - x).abs() < 1e-3 && (gy - y).abs() < 1e-3,
                        "walker {id}, frame {k}: ({gx}, {gy}) vs ({x}, {y})"
                    );
                    assert_eq!(p[1], 0.0, "on the ground");
                    checked += 1;
                }
                None => assert_eq!(scales[k as usize], [0.0; 3], "walker {id} absent at frame {k} but shown"),
            }
        }
    }
    assert_eq!(checked, rows.len());
    assert!(checked > 1000, "{checked} walker-frames checked");
    // The ground spans the stretch: x from 0 to 48 m (the street's cells), world y = −Z.
    let (lo, hi) = r.ground;
    assert!((f64::from(lo[0] + r.origin[0]) - 0.0).abs() < 1e-3, "{lo:?} {:?}", r.origin);
    assert!((f64::from(hi[0] + r.origin[0]) - 48.0).abs() < 1e-3, "{hi:?} {:?}", r.origin);
    assert_eq!((lo[1], hi[1]), (0.0, 0.0), "flat");
}

#[test]
fn library_and_city_glbs_validate() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (lib, city) = (d.join("lib.db"), d.join("city.db"));
    let o = crowdpatch(&["bake", "--template", "building", "--count", "2", "--seed", "3", "--out", s(&lib)]);
    assert!(o.status.success(), "{}", text(&o));
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/blocks.geojson");
    let o = crowdpatch(&["city", "--map", s(&map), "--out", s(&city)]);
    assert!(o.status.success(), "{}", text(&o));
    for (name, source) in [("lib.glb", vec!["--library", s(&lib)]), ("city.glb", vec!["--city", s(&city)])] {
        let glb = d.join(name);
        let o = crowdpatch(
            &[&["export-gltf", "--points", "--sample-dt", "0.5"][..], &source, &["--out", s(&glb)]].concat(),
        );
        assert!(o.status.success(), "{name}: {}", text(&o));
        let (errors, messages) = validate(&glb);
        assert_eq!(errors, 0, "{name}: {messages}");
        assert!(!read(&glb).walkers.is_empty(), "{name}: walkers");
        // And with the crowd as skinned humans.
        let db = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-tests-assets.db");
        let skinned = d.join(format!("skinned-{name}"));
        let o = crowdpatch(
            &[
                &["export-gltf", "--sample-dt", "0.5", "--seconds", "4", "--db", s(&db)][..],
                &source,
                &["--out", s(&skinned)],
            ]
            .concat(),
        );
        assert!(o.status.success(), "skinned {name}: {}", text(&o));
        // The validator takes minutes on this city's 2,895 skinned bodies (93 MB): it checks the
        // library's here, the street test above the street's, and a small city's below; this
        // city's is read back.
        if name == "lib.glb" {
            let (errors, messages) = validate(&skinned);
            assert_eq!(errors, 0, "skinned {name}: {messages}");
        }
        let g = gltf::Gltf::from_slice(&std::fs::read(&skinned).unwrap()).unwrap();
        assert!(g.skins().count() > 0, "skinned {name}: bodies");
    }

    // A small city (three buildings, about 600 skinned bodies, 21 MB), validated: the city's
    // skinned export goes through the validator too.
    let (lat, lon) = (46.5195f64, 6.632f64);
    let (per_m_lat, per_m_lon) = (1.0 / 111_320.0, 1.0 / (111_320.0 * lat.to_radians().cos()));
    let building = |x: f64, y: f64, w: f64, h: f64| {
        let ring: Vec<[f64; 2]> = [(x, y), (x + w, y), (x + w, y + h), (x, y + h), (x, y)]
            .iter()
            .map(|&(x, y)| [lon + x * per_m_lon, lat + y * per_m_lat])
            .collect();
        serde_json::json!({ "type": "Feature", "properties": {}, "geometry": { "type": "Polygon", "coordinates": [ring] } })
    };
    let features = [building(0.0, 0.0, 15.0, 12.0), building(24.0, 0.0, 15.0, 12.0), building(0.0, 20.0, 39.0, 10.0)];
    let map = d.join("small.geojson");
    std::fs::write(&map, serde_json::json!({ "type": "FeatureCollection", "features": features }).to_string()).unwrap();
    let (small, glb) = (d.join("small.db"), d.join("skinned-small-city.glb"));
    let o = crowdpatch(&["city", "--map", s(&map), "--out", s(&small)]);
    assert!(o.status.success(), "{}", text(&o));
    let db = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-tests-assets.db");
    let o = crowdpatch(&[
        "export-gltf",
        "--city",
        s(&small),
        "--sample-dt",
        "0.5",
        "--seconds",
        "4",
        "--db",
        s(&db),
        "--out",
        s(&glb),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (errors, messages) = validate(&glb);
    assert_eq!(errors, 0, "skinned small city: {messages}");
    let g = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).unwrap();
    assert!(g.skins().count() > 100, "skinned small city: {} bodies", g.skins().count());
}

#[test]
fn export_gltf_refuses_what_it_cannot_write_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.glb");
    let db = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-tests-assets.db");
    let street = ["export-gltf", "--street", "--from", "0", "--to", "32", "--out", s(&out)];
    for (extra, says) in [
        (&["--lod", "9", "--db", s(&db)][..], "no template with LOD 9"),
        (&["--points", "--lod", "1"][..], "cannot be used with"),
        (&["--points", "--seconds", "5000"][..], "[0, 3600] s"),
        (&["--points", "--sample-dt", "0.001", "--seconds", "3600"][..], "more than 1000000"),
    ] {
        let o = crowdpatch(&[&street[..], extra].concat());
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {t}");
        assert!(t.contains(says), "{extra:?}: {t}");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "{extra:?} wrote something");
    }
}

/// A human template as a rigged character (`export-gltf --template`): 0 validator errors, and
/// read back with the `gltf` crate its skin is the template's skeleton (names, hierarchy), its
/// inverse bind matrices invert the bind posture its node hierarchy gives, its mesh is the
/// LOD's with weights summing to 1, and every animation, read at its keyframes, poses the
/// skeleton as the project's own `evaluate` does (world joint positions within 0.1 mm) — the
/// reader composes the node transforms itself, sharing no code with the writer.
#[test]
fn a_template_glb_is_a_rigged_character_that_moves_as_the_project_animates_it() {
    use crowdpatch::crowd::assets::{AnimationCache, AssetDb, Detail, PoseOutput, evaluate};
    use glam::{Mat4, Quat, Vec3};

    let dir = tempfile::tempdir().unwrap();
    let db = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-tests-assets.db");
    let assets = AssetDb::open_or_build(&db).expect("asset database").assets;
    let t = &assets.templates[1];
    let name = &t.template.name;
    let glb = dir.path().join("human.glb");
    let o = crowdpatch(&["export-gltf", "--template", name, "--appearance", "2", "--db", s(&db), "--out", s(&glb)]);
    assert!(o.status.success(), "{}", text(&o));
    let (errors, messages) = validate(&glb);
    assert_eq!(errors, 0, "{messages}");

    let bytes = std::fs::read(&glb).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).expect("a GLB the gltf crate reads");
    let blob = g.blob.clone().expect("a BIN chunk");
    let skin = g.skins().next().expect("a skin");
    let joints: Vec<usize> = skin.joints().map(|n| n.index()).collect();
    let skeleton = &t.template.skeleton;
    assert_eq!(joints.len(), skeleton.joints.len());
    let mut parent = HashMap::new();
    for n in g.nodes() {
        for c in n.children() {
            parent.insert(c.index(), n.index());
        }
    }
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let node = g.nodes().nth(joints[j]).unwrap();
        assert_eq!(node.name(), Some(joint.name.as_str()));
        assert_eq!(parent.get(&joints[j]).copied(), joint.parent.map(|p| joints[usize::from(p)]), "{}", joint.name);
    }
    // World transforms of the joints from local ones, parents first (as glTF composes them).
    let world_of = |local: &dyn Fn(usize) -> Mat4| -> Vec<Mat4> {
        let mut world: Vec<Mat4> = Vec::with_capacity(joints.len());
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let up = joint.parent.map_or(Mat4::IDENTITY, |p| world[usize::from(p)]);
            world.push(up * local(j));
        }
        world
    };
    let rest: Vec<(Vec3, Quat)> = joints
        .iter()
        .map(|&n| {
            let (t, r, _) = g.nodes().nth(n).unwrap().transform().decomposed();
            (Vec3::from(t), Quat::from_array(r))
        })
        .collect();
    let bind = world_of(&|j| Mat4::from_rotation_translation(rest[j].1, rest[j].0));
    let reader = skin.reader(|_| Some(&blob[..]));
    let inverse: Vec<Mat4> =
        reader.read_inverse_bind_matrices().unwrap().map(|m| Mat4::from_cols_array_2d(&m)).collect();
    for (j, (ib, w)) in inverse.iter().zip(&bind).enumerate() {
        assert!((*ib * *w).abs_diff_eq(Mat4::IDENTITY, 1e-4), "joint {j}: inverse bind · bind is not the identity");
    }

    let mesh = &t.template.lods[0];
    let prim = g.meshes().next().unwrap().primitives().next().unwrap();
    let r = prim.reader(|_| Some(&blob[..]));
    let positions: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
    assert_eq!(positions.len(), mesh.positions.len());
    assert!(positions.iter().zip(&mesh.positions).all(|(a, b)| Vec3::from(*a).distance(*b) < 1e-6));
    let weights: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
    assert!(weights.iter().all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-5));
    let vj: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
    assert_eq!(vj, mesh.joints);
    let colours: Vec<[f32; 4]> = r.read_colors(0).unwrap().into_rgba_f32().collect();
    let set = &t.template.appearances[2];
    assert!(colours.iter().zip(&mesh.regions).all(|(c, &reg)| c[..3] == set.colours[usize::from(reg)]));

    // Every clip an animation; each read at its keyframes poses the skeleton as `evaluate`.
    let clips: Vec<_> = t.skeletal.iter().filter(|c| !c.keyframes.is_empty() && c.frequency > 0.0).collect();
    assert_eq!(g.animations().count(), clips.len());
    let (mut cache, mut pose) = (AnimationCache::new(skeleton), PoseOutput::default());
    let mut worst = 0f32;
    for (anim, clip) in g.animations().zip(&clips) {
        assert_eq!(anim.name(), Some(clip.name.as_str()));
        let mut rotations: HashMap<usize, Vec<Quat>> = HashMap::new();
        let mut translations: HashMap<usize, Vec<Vec3>> = HashMap::new();
        for ch in anim.channels() {
            let r = ch.reader(|_| Some(&blob[..]));
            let node = ch.target().node().index();
            match r.read_outputs().unwrap() {
                ReadOutputs::Rotations(q) => {
                    rotations.insert(node, q.into_f32().map(Quat::from_array).collect());
                }
                ReadOutputs::Translations(p) => {
                    translations.insert(node, p.map(Vec3::from).collect());
                }
                _ => panic!("{}: an unexpected channel", clip.name),
            }
        }
        for k in [0, clip.keyframes.len() / 2, clip.keyframes.len() - 1] {
            let world = world_of(&|j| {
                let n = joints[j];
                let q = rotations.get(&n).map_or(rest[j].1, |v| v[k]);
                let p = translations.get(&n).map_or(rest[j].0, |v| v[k]);
                Mat4::from_rotation_translation(q, p)
            });
            evaluate(skeleton, clip, k as f32 / clip.frequency, Detail::Full, &mut cache, &mut pose);
            for (w, expected) in world.iter().zip(&pose.world) {
                worst = worst.max(w.w_axis.truncate().distance(expected.translation));
            }
        }
    }
    assert!(worst < 1e-4, "{}: a joint {worst} m from where the project poses it", t.template.name);

    // What cannot be exported is refused in one line, exit 2, nothing written.
    for (extra, says) in [
        (&["--template", "nobody"][..], "has no template \"nobody\""),
        (&["--template", name, "--lod", "9"][..], "not 9"),
        (&["--template", name, "--appearance", "999"][..], "not 999"),
    ] {
        let out = dir.path().join("refused.glb");
        let o = crowdpatch(&[&["export-gltf", "--db", s(&db), "--out", s(&out)][..], extra].concat());
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {t}");
        assert!(t.contains(says) && t.lines().count() == 1, "{extra:?}: {t}");
        assert!(!out.exists(), "{extra:?} wrote a file");
    }
}

/// A world stretch with its crowd as skinned humans (`export-gltf` without `--points`): 0
/// validator errors; every walker's root node plays exactly the positions and presence of the
/// marker export (itself checked against the CSV trajectory file above); one skin per body
/// with the template's 55 joints; and, composed by this reader from the node transforms, every
/// shown walker stands on the ground with its head at a human height above its root.
#[test]
fn a_street_glb_of_skinned_humans_walks_where_the_markers_walk() {
    use glam::{Mat4, Quat, Vec3};
    let dir = tempfile::tempdir().unwrap();
    let db = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-tests-assets.db");
    let (skinned, points) = (dir.path().join("skinned.glb"), dir.path().join("points.glb"));
    let stretch = ["--street", "--from", "0", "--to", "32", "--sample-dt", "0.25", "--seconds", "4"];
    let o = crowdpatch(&[&["export-gltf", "--db", s(&db)][..], &stretch, &["--out", s(&skinned)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(skinned humans)"), "{}", text(&o));
    let o = crowdpatch(&[&["export-gltf", "--points"][..], &stretch, &["--out", s(&points)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let (errors, messages) = validate(&skinned);
    assert_eq!(errors, 0, "{messages}");

    let markers = read(&points).walkers;
    let bytes = std::fs::read(&skinned).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = g.blob.clone().unwrap();
    let by_name: HashMap<String, usize> = g.nodes().map(|n| (n.name().unwrap_or("").to_string(), n.index())).collect();
    // Every channel's outputs, by (node, path).
    let mut rotations: HashMap<usize, Vec<Quat>> = HashMap::new();
    let mut translations: HashMap<usize, Vec<Vec3>> = HashMap::new();
    let mut scales: HashMap<usize, Vec<Vec3>> = HashMap::new();
    for anim in g.animations() {
        for ch in anim.channels() {
            let node = ch.target().node().index();
            match ch.reader(|_| Some(&blob[..])).read_outputs().unwrap() {
                ReadOutputs::Rotations(q) => drop(rotations.insert(node, q.into_f32().map(Quat::from_array).collect())),
                ReadOutputs::Translations(p) => drop(translations.insert(node, p.map(Vec3::from).collect())),
                ReadOutputs::Scales(p) => drop(scales.insert(node, p.map(Vec3::from).collect())),
                ReadOutputs::MorphTargetWeights(_) => panic!("no morph targets"),
            }
        }
    }
    assert_eq!(g.skins().count(), g.nodes().filter(|n| n.skin().is_some()).count());
    assert!(g.skins().all(|s| s.joints().count() == 55), "every body's skeleton has the rig's 55 joints");
    let children: HashMap<usize, Vec<usize>> =
        g.nodes().map(|n| (n.index(), n.children().map(|c| c.index()).collect())).collect();
    let (mut shown, mut strides) = (0, 0);
    for (id, (positions, present)) in &markers {
        let root = by_name[&format!("walker {id}")];
        let (t, sc) = (&translations[&root], &scales[&root]);
        assert_eq!(t.len(), positions.len());
        for k in 0..positions.len() {
            assert!(
                Vec3::from(positions[k]).distance(t[k]) < 1e-4,
                "walker {id} frame {k}: {:?} vs {:?}",
                t[k],
                positions[k]
            );
            assert_eq!(sc[k].to_array(), present[k], "walker {id} frame {k}: shown as the marker is");
        }
        // Pose: compose the skeleton in the walker's own frame at every shown frame.
        let pelvis = children[&root][0];
        let mut stride = (f32::MAX, f32::MIN);
        let frames_shown = present.iter().filter(|p| **p == [1.0; 3]).count();
        for k in (0..positions.len()).filter(|&k| present[k] == [1.0; 3]) {
            let mut world: HashMap<usize, Mat4> = HashMap::new();
            let mut stack = vec![(pelvis, Mat4::IDENTITY)];
            while let Some((n, up)) = stack.pop() {
                let (rest_t, rest_r, _) = g.nodes().nth(n).unwrap().transform().decomposed();
                let tr = translations.get(&n).map_or(Vec3::from(rest_t), |v| v[k]);
                let r = rotations.get(&n).map_or(Quat::from_array(rest_r), |v| v[k]);
                let m = up * Mat4::from_rotation_translation(r, tr);
                world.insert(n, m);
                stack.extend(children[&n].iter().map(|&c| (c, m)));
            }
            let at = |joint: &str| world[&by_name[&format!("walker {id} {joint}")]].w_axis.truncate();
            let (head, feet) = (at("head"), [at("foot_l"), at("foot_r")]);
            // The head joint (the base of the skull) of a child (1.25 m) is at about 1.0 m.
            assert!((0.75..2.0).contains(&head.y), "walker {id} frame {k}: head at {head}");
            assert!(head.x.hypot(head.z) < 0.5, "walker {id} frame {k}: head {head} not over its root");
            assert!(feet.iter().all(|f| (-0.05..0.3).contains(&f.y)), "walker {id} frame {k}: feet at {feet:?}");
            stride = (stride.0.min(feet[0].z), stride.1.max(feet[0].z));
            shown += 1;
        }
        // Walking: over two seconds shown, the left foot swings back and forth (a pose that
        // did not play its clip would hold it still).
        if frames_shown >= 8 {
            assert!(stride.1 - stride.0 > 0.2, "walker {id}: the left foot moves {} m", stride.1 - stride.0);
            strides += 1;
        }
    }
    assert!(strides > 10, "{strides} walkers seen walking");
    assert!(shown > 200, "{shown} walker-frames posed");
}
