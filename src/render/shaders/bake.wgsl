// Impostor bake (book 7.2.4, Fig. 7.1): a posed mesh rendered orthographically from every view
// of the layout into two atlases, normals (RGB, character space) and body UVs (RG); alpha
// marks coverage. `instance_index` selects the view's matrix.

@group(0) @binding(0) var<storage, read> views: array<mat4x4<f32>>;

struct BakeVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

struct BakeVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) uv: vec2<f32>,
};

struct BakeOut {
    @location(0) normal: vec4<f32>,
    @location(1) uv: vec4<f32>,
};

@vertex
fn vs_main(v: BakeVertex, @builtin(instance_index) view: u32) -> BakeVarying {
    var out: BakeVarying;
    out.clip = views[view] * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    out.uv = v.uv;
    return out;
}

@fragment
fn fs_main(v: BakeVarying) -> BakeOut {
    var out: BakeOut;
    out.normal = vec4<f32>(normalize(v.normal) * 0.5 + 0.5, 1.0);
    out.uv = vec4<f32>(v.uv, 0.0, 1.0);
    return out;
}
