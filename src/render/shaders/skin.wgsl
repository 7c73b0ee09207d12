// Linear blend skinning with a quaternion + translation palette (book eq. 7.1; the two vec4 per
// joint of 7.2.2). The same function serves the deformable vertex shader and the compute
// pre-pass, so the readback test of one checks both.

struct Joint {
    rotation: vec4<f32>,
    translation: vec4<f32>,
};

struct Skinned {
    position: vec3<f32>,
    normal: vec3<f32>,
};

fn skin(base: u32, p: vec3<f32>, n: vec3<f32>, joints: vec4<u32>, weights: vec4<f32>) -> Skinned {
    var sp = vec3<f32>(0.0);
    var sn = vec3<f32>(0.0);
    var sw = 0.0;
    for (var k = 0u; k < 4u; k++) {
        let w = weights[k];
        if w == 0.0 {
            continue;
        }
        let j = palette[base + joints[k]];
        sp += w * (quat_rotate(j.rotation, p) + j.translation.xyz);
        sn += w * quat_rotate(j.rotation, n);
        sw += w;
    }
    if sw <= 1e-8 {
        return Skinned(p, n);
    }
    let len = length(sn);
    var nn = n;
    if len > 1e-12 {
        nn = sn / len;
    }
    return Skinned(sp / sw, nn);
}
