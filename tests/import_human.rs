//! glTF import of a human template (`crowd::assets::import_human_glb`): a built-in template
//! exported (`write_template_glb`) and imported back has the same skeleton and mesh within
//! 1 mm; bad files (no skin, two skins, lines, a missing attribute, a hierarchy loop, a NaN)
//! each get their own error.

use std::path::Path;

use crowdpatch::crowd::assets::{AssetDb, HumanKind, ImportError, RigMapping, import_human_glb, write_template_glb};
use serde_json::Value;

fn exported(template: usize) -> (Vec<u8>, crowdpatch::crowd::assets::HumanTemplate) {
    let db = Path::new(env!("CARGO_TARGET_TMPDIR")).join("import-tests-assets.db");
    let assets = AssetDb::open_or_build(&db).expect("asset database").assets;
    let t = &assets.templates[template];
    let mut glb = Vec::new();
    write_template_glb(t, 0, 0, &mut glb).unwrap();
    (glb, t.template.clone())
}

/// The GLB's JSON chunk and binary chunk.
fn split(glb: &[u8]) -> (Value, Vec<u8>) {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    (doc, glb[20 + json_len + 8..].to_vec())
}

/// A GLB of `doc` and `bin` (the container written by hand: the test shares no writer code).
fn join(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

#[test]
fn an_exported_template_imports_back_with_the_same_skeleton_and_mesh() {
    for template in [0, 2] {
        let (glb, original) = exported(template);
        // Imported as another kind: its reference rig must not show through where the file
        // has the joints (all of them here).
        let kind = if original.kind == HumanKind::Child { HumanKind::Man } else { HumanKind::Child };
        let back = import_human_glb(&glb, "again", kind, &RigMapping::shipped()).unwrap();
        let (a, b) = (&original.skeleton.joints, &back.skeleton.joints);
        assert_eq!(a.len(), b.len());
        for (a, b) in a.iter().zip(b) {
            assert_eq!((&a.name, a.parent), (&b.name, b.parent));
            let d = a.bind.translation.distance(b.bind.translation);
            assert!(d < 1e-3, "{}: bind offset {d} m away", a.name);
        }
        let (m0, m1) = (&original.lods[0], &back.lods[0]);
        assert_eq!(m0.positions.len(), m1.positions.len());
        let worst = m0.positions.iter().zip(&m1.positions).map(|(p, q)| p.distance(*q)).fold(0f32, f32::max);
        assert!(worst < 1e-3, "{}: a vertex {worst} m away", original.name);
        assert_eq!(m0.indices, m1.indices);
        // The same skin: weights on the same joints (the writer renormalises the sums to 1).
        for ((j0, w0), (j1, w1)) in m0.joints.iter().zip(&m0.weights).zip(m1.joints.iter().zip(&m1.weights)) {
            let weight_on = |js: &[u16; 4], ws: &[f32; 4], j: u16| -> f32 {
                js.iter().zip(ws).filter(|(k, _)| **k == j).map(|(_, w)| w).sum()
            };
            for &j in j0.iter().chain(j1) {
                let (x, y) = (weight_on(j0, w0, j), weight_on(j1, w1, j));
                assert!((x - y).abs() < 1e-4, "joint {j}: weight {x} exported, {y} imported");
            }
        }
        // The regions come back from the vertex colours: one imported region per original one
        // (two of the same colour merge), drawn in the exported colour by appearance set 0.
        let exported_set = &original.appearances[0];
        let mut region_map = std::collections::BTreeMap::new();
        for (&r0, &r1) in m0.regions.iter().zip(&m1.regions) {
            assert_eq!(*region_map.entry(r0).or_insert(r1), r1, "region {r0} split on import");
            let (c0, c1) = (exported_set.colours[usize::from(r0)], back.appearances[0].colours[usize::from(r1)]);
            assert!(c0.iter().zip(c1).all(|(a, b)| (a - b).abs() < 2e-3), "{c0:?} came back as {c1:?}");
        }
        // Four LODs, each coarser, every weight summing to 1; ten distinct appearance sets.
        assert_eq!(back.lods.len(), 4);
        assert!(back.lods.windows(2).all(|w| w[1].triangle_count() < w[0].triangle_count()));
        assert!(back.lods.iter().flat_map(|m| &m.weights).all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-5));
        assert_eq!(back.appearances.len(), 10);
        assert!((back.proportions.height - original.proportions.height).abs() < 0.05);
    }
}

#[test]
fn bad_characters_get_their_own_error() {
    let (glb, original) = exported(0);
    let (doc, bin) = split(&glb);
    let import =
        |doc: &Value, bin: &[u8]| import_human_glb(&join(doc, bin), "x", original.kind, &RigMapping::shipped());
    assert!(import(&doc, &bin).is_ok(), "the unedited file imports");

    let mut d = doc.clone();
    d.as_object_mut().unwrap().remove("skins");
    d["nodes"][0].as_object_mut().unwrap().remove("skin");
    assert!(matches!(import(&d, &bin), Err(ImportError::Skins(0))));

    let mut d = doc.clone();
    let skin = d["skins"][0].clone();
    d["skins"].as_array_mut().unwrap().push(skin);
    assert!(matches!(import(&d, &bin), Err(ImportError::Skins(2))));

    let mut d = doc.clone();
    d["meshes"][0]["primitives"][0]["mode"] = 1.into();
    assert!(matches!(import(&d, &bin), Err(ImportError::NotTriangles { .. })));

    for attribute in ["NORMAL", "JOINTS_0", "WEIGHTS_0"] {
        let mut d = doc.clone();
        d["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap().remove(attribute);
        match import(&d, &bin) {
            Err(ImportError::MissingAttribute { attribute: a, .. }) => assert_eq!(a, attribute),
            other => panic!("without {attribute}: {other:?}"),
        }
    }

    // The pelvis (node 1) made a child of its own child: a loop.
    let mut d = doc.clone();
    let child = d["nodes"][1]["children"][0].as_u64().unwrap() as usize;
    d["nodes"][child]["children"].as_array_mut().unwrap().push(1.into());
    assert!(matches!(import(&d, &bin), Err(ImportError::HierarchyLoop(_))), "{:?}", import(&d, &bin).err());

    // A NaN in the first vertex's position.
    let position = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].as_u64().unwrap() as usize;
    let view = doc["accessors"][position]["bufferView"].as_u64().unwrap() as usize;
    let at = doc["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize;
    let mut b = bin.clone();
    b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(matches!(import(&doc, &b), Err(ImportError::NotFinite(_))));

    // Not glTF at all; a mapping that names no pelvis; one naming a joint the rig lacks.
    assert!(matches!(
        import_human_glb(b"notes", "x", HumanKind::Man, &RigMapping::shipped()),
        Err(ImportError::Gltf(_))
    ));
    let none = RigMapping::default();
    assert!(matches!(import_human_glb(&glb, "x", HumanKind::Man, &none), Err(ImportError::NoPelvis { mapped: 0 })));
    let mut wrong = RigMapping::shipped();
    wrong.joints.insert("pelvis".into(), "tail".into());
    assert!(matches!(import_human_glb(&glb, "x", HumanKind::Man, &wrong), Err(ImportError::UnknownJoint { .. })));
}

/// A source without fingers (its mapping leaves them out): the fingers' weight goes to the
/// hands, and the finger joints, still in the rig for the clips, carry no vertex.
#[test]
fn joints_the_source_lacks_are_in_the_rig_but_move_no_vertex() {
    let (glb, original) = exported(0);
    let mut mapping = RigMapping::shipped();
    let fingers = ["thumb", "index", "middle", "ring", "pinky"];
    mapping.joints.retain(|from, _| !fingers.iter().any(|f| from.starts_with(f)));
    let back = import_human_glb(&glb, "no fingers", original.kind, &mapping).unwrap();
    assert_eq!(back.skeleton.joints.len(), original.skeleton.joints.len());
    let finger_joints: Vec<u16> = (0..back.skeleton.joints.len() as u16)
        .filter(|&j| fingers.iter().any(|f| back.skeleton.joints[usize::from(j)].name.starts_with(f)))
        .collect();
    assert_eq!(finger_joints.len(), 30);
    let m = &back.lods[0];
    for (js, ws) in m.joints.iter().zip(&m.weights) {
        for (j, w) in js.iter().zip(ws) {
            assert!(*w == 0.0 || !finger_joints.contains(j), "a vertex weighs {w} on finger joint {j}");
        }
    }
    let hand_l = back.skeleton.find("hand_l").unwrap();
    let on = |mesh: &crowdpatch::crowd::assets::BodyMesh, j: u16| -> f32 {
        mesh.joints
            .iter()
            .zip(&mesh.weights)
            .flat_map(|(js, ws)| js.iter().zip(ws))
            .filter(|(k, _)| **k == j)
            .map(|(_, w)| w)
            .sum()
    };
    assert!(on(m, hand_l) > on(&original.lods[0], hand_l) + 1.0, "the left fingers' weight went to the left hand");
}

/// `glb` with `image` (encoded as `mime`) embedded as the first material's base-colour
/// texture, the factor (1, 0.5, 1) and no vertex colours.
fn with_texture(glb: &[u8], image: &[u8], mime: &str) -> Vec<u8> {
    let (mut doc, mut bin) = split(glb);
    doc["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap().remove("COLOR_0");
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let offset = bin.len();
    bin.extend_from_slice(image);
    let views = doc["bufferViews"].as_array_mut().unwrap();
    views.push(serde_json::json!({ "buffer": 0, "byteOffset": offset, "byteLength": image.len() }));
    let view = views.len() - 1;
    doc["buffers"][0]["byteLength"] = bin.len().into();
    doc["images"] = serde_json::json!([{ "bufferView": view, "mimeType": mime }]);
    doc["textures"] = serde_json::json!([{ "source": 0 }]);
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = serde_json::json!({ "index": 0 });
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = serde_json::json!([1.0, 0.5, 1.0, 1.0]);
    join(&doc, &bin)
}

fn encoded(img: &image::RgbaImage, format: image::ImageFormat) -> Vec<u8> {
    let mut bytes = Vec::new();
    match format {
        // JPEG has no alpha channel.
        image::ImageFormat::Jpeg => image::DynamicImage::ImageRgba8(img.clone())
            .to_rgb8()
            .write_to(&mut std::io::Cursor::new(&mut bytes), format),
        _ => img.write_to(&mut std::io::Cursor::new(&mut bytes), format),
    }
    .unwrap();
    bytes
}

/// A material's embedded base-colour texture tints its region: its mean colour (linear, by
/// alpha) times the factor.
#[test]
fn a_base_colour_texture_tints_its_region() {
    let (glb, original) = exported(0);
    // A 4 × 4 PNG: half red (sRGB 255, 0, 0), half blue (0, 0, 255), opaque.
    let img = image::RgbaImage::from_fn(4, 4, |x, _| {
        if x < 2 { image::Rgba([255, 0, 0, 255]) } else { image::Rgba([0, 0, 255, 255]) }
    });
    let glb = with_texture(&glb, &encoded(&img, image::ImageFormat::Png), "image/png");
    let back = import_human_glb(&glb, "tinted", original.kind, &RigMapping::shipped()).unwrap();
    let c = back.appearances[0].colours[0];
    assert!((c[0] - 0.5).abs() < 1e-3 && c[1].abs() < 1e-3 && (c[2] - 0.5).abs() < 1e-3, "{c:?}");
    assert!(back.lods[0].regions.iter().all(|&r| r == 0), "one material: one region");
}

/// The same with a JPEG texture (what Blender and most scanned characters embed): a uniform
/// sRGB (255, 128, 0) is linear (1, 0.216, 0), times the factor; JPEG is lossy, so 2 % of slack.
#[test]
fn a_jpeg_base_colour_texture_tints_its_region() {
    let (glb, original) = exported(0);
    let img = image::RgbaImage::from_pixel(16, 16, image::Rgba([255, 128, 0, 255]));
    let glb = with_texture(&glb, &encoded(&img, image::ImageFormat::Jpeg), "image/jpeg");
    let back = import_human_glb(&glb, "tinted", original.kind, &RigMapping::shipped()).unwrap();
    let c = back.appearances[0].colours[0];
    let want = [1.0, 0.5 * (128.0f32 / 255.0).powf(2.2), 0.0];
    assert!(c.iter().zip(want).all(|(c, w)| (c - w).abs() < 0.02), "{c:?} vs {want:?}");
}

/// A character re-bound by [`rebound`].
struct Rebound {
    /// The GLB.
    glb: Vec<u8>,
    /// Each joint's bind position in it, by name.
    bind: std::collections::BTreeMap<String, glam::Vec3>,
    /// Its mesh turned back by the test's own skinning (the inverse turns, the same weights):
    /// what the importer should make of it.
    turned_back: Vec<glam::Vec3>,
}

/// `glb` (a template the project exported, bound in the rig's posture) re-bound the way a
/// character from another tool comes: its upper arms raised to the horizontal (a T-pose) and
/// its legs `leg_degrees` apart, the mesh posed there by its own skin weights, new inverse
/// bind matrices and joint nodes. Written with the test's own skinning and glam, sharing no
/// code with the importer.
fn rebound(glb: &[u8], leg_degrees: f32) -> Rebound {
    use glam::{Mat4, Quat, Vec3};
    let (mut doc, mut bin) = split(glb);
    let g = gltf::Gltf::from_slice(glb).unwrap();
    let skin = g.skins().next().unwrap();
    let read_blob = |_: gltf::Buffer<'_>| Some(&bin[..]);
    let slots: Vec<usize> = skin.joints().map(|n| n.index()).collect();
    let ibm: Vec<Mat4> =
        skin.reader(read_blob).read_inverse_bind_matrices().unwrap().map(|m| Mat4::from_cols_array_2d(&m)).collect();
    let at: Vec<Vec3> = ibm.iter().map(|m| m.inverse().w_axis.truncate()).collect();
    let names: Vec<String> = slots.iter().map(|&n| g.nodes().nth(n).unwrap().name().unwrap().to_owned()).collect();
    let slot = |name: &str| names.iter().position(|n| n == name).unwrap();
    let mut parent = vec![None; g.nodes().count()];
    for n in g.nodes() {
        for c in n.children() {
            parent[c.index()] = Some(n.index());
        }
    }
    // Each slot's rotation about its pivot: the whole subtree of a raised bone turns with it.
    let mut turn: Vec<(Quat, Vec3)> = vec![(Quat::IDENTITY, Vec3::ZERO); slots.len()];
    let mut raise = |joint: &str, child: &str, to: Vec3| {
        let (j, c) = (slot(joint), slot(child));
        let q = Quat::from_rotation_arc((at[c] - at[j]).normalize(), to.normalize());
        for s in 0..slots.len() {
            let mut node = Some(slots[s]);
            while let Some(n) = node {
                if n == slots[j] {
                    turn[s] = (q, at[j]);
                }
                node = parent[n];
            }
        }
    };
    for (side, x) in [("l", 1.0f32), ("r", -1.0)] {
        raise(&format!("upper_arm_{side}"), &format!("lower_arm_{side}"), Vec3::new(x, 0.0, 0.0));
        let (s, c) = (leg_degrees.to_radians().sin(), leg_degrees.to_radians().cos());
        raise(&format!("thigh_{side}"), &format!("calf_{side}"), Vec3::new(x * s, -c, 0.0));
    }
    let moved = |s: usize, p: Vec3| turn[s].0 * (p - turn[s].1) + turn[s].1;
    let unmoved = |s: usize, p: Vec3| turn[s].0.inverse() * (p - turn[s].1) + turn[s].1;
    let prim = g.meshes().next().unwrap().primitives().next().unwrap();
    let r = prim.reader(read_blob);
    let joints: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
    let weights: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
    let skinned = |p: Vec3, i: usize, point: bool| -> Vec3 {
        (0..4)
            .map(|k| {
                let s = usize::from(joints[i][k]);
                weights[i][k] * if point { moved(s, p) } else { turn[s].0 * p }
            })
            .sum()
    };
    let positions: Vec<Vec3> =
        r.read_positions().unwrap().enumerate().map(|(i, p)| skinned(p.into(), i, true)).collect();
    let normals: Vec<Vec3> =
        r.read_normals().unwrap().enumerate().map(|(i, n)| skinned(n.into(), i, false).normalize()).collect();
    let turned_back: Vec<Vec3> = positions
        .iter()
        .enumerate()
        .map(|(i, &p)| (0..4).map(|k| weights[i][k] * unmoved(usize::from(joints[i][k]), p)).sum())
        .collect();
    let world: Vec<Mat4> =
        (0..slots.len()).map(|s| Mat4::from_rotation_translation(turn[s].0, moved(s, at[s]))).collect();

    // The new data appended to the binary chunk, the accessors pointed at it.
    let mut append = |doc: &mut Value, accessor: usize, floats: Vec<f32>| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let offset = bin.len();
        bin.extend(floats.iter().flat_map(|f| f.to_le_bytes()));
        let views = doc["bufferViews"].as_array_mut().unwrap();
        views.push(serde_json::json!({ "buffer": 0, "byteOffset": offset, "byteLength": floats.len() * 4 }));
        let view = views.len() - 1;
        doc["accessors"][accessor]["bufferView"] = view.into();
        doc["accessors"][accessor].as_object_mut().unwrap().remove("byteOffset");
        doc["buffers"][0]["byteLength"] = bin.len().into();
    };
    let attribute =
        |doc: &Value, name: &str| doc["meshes"][0]["primitives"][0]["attributes"][name].as_u64().unwrap() as usize;
    let (pa, na) = (attribute(&doc, "POSITION"), attribute(&doc, "NORMAL"));
    let ia = doc["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize;
    append(&mut doc, pa, positions.iter().flat_map(|p| p.to_array()).collect());
    let (lo, hi) = positions.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    doc["accessors"][pa]["min"] = serde_json::json!(lo.to_array());
    doc["accessors"][pa]["max"] = serde_json::json!(hi.to_array());
    append(&mut doc, na, normals.iter().flat_map(|n| n.to_array()).collect());
    append(&mut doc, ia, world.iter().flat_map(|m| m.inverse().to_cols_array()).collect());
    // Joint nodes as a tool writes them: local rotation and translation of the new bind.
    for (s, &node) in slots.iter().enumerate() {
        let local = match parent[node].and_then(|p| slots.iter().position(|&n| n == p)) {
            Some(ps) => world[ps].inverse() * world[s],
            None => world[s],
        };
        let (_, q, t) = local.to_scale_rotation_translation();
        doc["nodes"][node]["translation"] = serde_json::json!(t.to_array());
        doc["nodes"][node]["rotation"] = serde_json::json!(q.to_array());
    }
    // Its clips were made for the old bind.
    doc.as_object_mut().unwrap().remove("animations");
    let bind = names.iter().cloned().zip((0..slots.len()).map(|s| world[s].w_axis.truncate())).collect();
    Rebound { glb: join(&doc, &bin), bind, turned_back }
}

/// A character bound in a T-pose (arms out, legs 12° apart) is turned onto the rig's posture:
/// its skeleton and mesh come back where the template it was made from has them, and it walks
/// like that template — checked against the original template, not against the importer.
#[test]
fn a_character_bound_in_a_t_pose_is_turned_onto_the_rigs_posture() {
    use crowdpatch::crowd::assets::{AnimationCache, Detail, PoseOutput, evaluate, import_human, locomotion};
    for template in [0, 2] {
        let (glb, original) = exported(template);
        let plain = import_human(&glb, "plain", original.kind, &RigMapping::shipped()).unwrap();
        assert!(plain.reposed.is_empty(), "a file bound in the rig's posture is taken as it is: {:?}", plain.reposed);

        let Rebound { glb: tposed, bind, turned_back } = rebound(&glb, 12.0);
        // The file really is a T-pose: hands level with the shoulders, ankles apart.
        for side in ["l", "r"] {
            let (shoulder, hand) = (bind[&format!("upper_arm_{side}")], bind[&format!("hand_{side}")]);
            assert!((hand.y - shoulder.y).abs() < 0.01, "{side}: hand at {hand}, shoulder at {shoulder}");
        }
        let back = import_human(&tposed, "tposed", original.kind, &RigMapping::shipped()).unwrap();
        let turned: Vec<&str> = back.reposed.iter().map(|r| r.joint.as_str()).collect();
        assert_eq!(turned, ["upper_arm_l", "upper_arm_r", "thigh_l", "thigh_r"], "{:?}", back.reposed);
        for r in &back.reposed {
            let want = if r.joint.starts_with("thigh") { 12.0 } else { 82.0 };
            assert!((r.degrees - want).abs() < 1.0, "{}: turned {}°, raised {want}°", r.joint, r.degrees);
        }

        // The skeleton where the original's is.
        let (w0, w1) = (original.skeleton.bind_world(), back.template.skeleton.bind_world());
        for (j, (a, b)) in w0.iter().zip(&w1).enumerate() {
            let d = a.translation.distance(b.translation);
            assert!(d < 2e-3, "{}: {d} m from the original's bind position", original.skeleton.joints[j].name);
        }
        // The mesh: every vertex where the test's own skinning turns it back, and a vertex on
        // one joint where the original has it (a rigid turn undone). A blended vertex near a
        // shoulder or hip does not come back: blended skinning there does not invert.
        let (m0, m1) = (&original.lods[0], &back.template.lods[0]);
        for (i, (q, want)) in m1.positions.iter().zip(&turned_back).enumerate() {
            assert!(q.distance(*want) < 2e-3, "vertex {i}: {q}, turned back by the test {want}");
            if m0.weights[i].iter().copied().fold(0.0, f32::max) > 0.999 {
                let d = q.distance(m0.positions[i]);
                assert!(d < 2e-3, "rigid vertex {i} {d} m from the original's");
            }
        }
        let mut off: Vec<f32> = m0.positions.iter().zip(&m1.positions).map(|(p, q)| p.distance(*q)).collect();
        off.sort_by(f32::total_cmp);
        let q = |f: usize| off[off.len() * f / 100] * 1e3;
        eprintln!(
            "{}: T-pose re-bound and turned back, vertices off the original's p50 {:.2} mm, p90 {:.1}, p99 {:.1}, worst {:.1}",
            original.name,
            q(50),
            q(90),
            q(99),
            off[off.len() - 1] * 1e3
        );

        // It walks like the original: the same walk on both rigs puts every joint within 1 cm.
        let walk = |s: &crowdpatch::crowd::assets::Skeleton, p| locomotion::walk(s, p, 1.3);
        let (c0, c1) = (
            walk(&original.skeleton, &original.proportions),
            walk(&back.template.skeleton, &back.template.proportions),
        );
        // One cache per skeleton: a cache keeps its skeleton's inverse binds.
        let (mut k0, mut k1) = (AnimationCache::default(), AnimationCache::default());
        let (mut o0, mut o1) = (PoseOutput::default(), PoseOutput::default());
        for k in 0..10 {
            let phase = k as f32 / 10.0;
            let t = c0.time_of_phase(phase);
            evaluate(&original.skeleton, &c0, t, Detail::Body, &mut k0, &mut o0);
            evaluate(&back.template.skeleton, &c1, c1.time_of_phase(phase), Detail::Body, &mut k1, &mut o1);
            for (j, (a, b)) in o0.world.iter().zip(&o1.world).enumerate() {
                let d = a.translation.distance(b.translation);
                assert!(d < 0.01, "t = {t}: {} {d} m from the original's", original.skeleton.joints[j].name);
            }
        }
    }
}
