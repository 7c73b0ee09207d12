// The fragment stage the three representations share: one shading rule, so a human looks the
// same whichever LOD draws it.

struct HumanVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) @interpolate(flat) ids: vec4<u32>,  // appearance, template, level, unused
};

fn shade_human(v: HumanVarying, n: vec3<f32>, uv: vec2<f32>) -> vec4<f32> {
    let albedo = human_albedo(v.ids.y, v.ids.x, uv);
    let colour = albedo * lighting(v.world, n, v.clip.xy);
    return vec4<f32>(lod_tint(v.ids.z, colour), 1.0);
}
