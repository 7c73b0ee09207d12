// Deformable humans: skinned in the vertex shader from one storage buffer that holds every
// visible deformable human's palette (instance.data = its first joint).

@group(1) @binding(0) var<storage, read> palette: array<Joint>;

struct MeshVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) joints: vec4<u32>,
    @location(4) weights: vec4<f32>,
};

@vertex
fn vs_main(m: MeshVertex, inst: Instance) -> HumanVarying {
    let s = skin(inst.data.x, m.position, m.normal, m.joints, m.weights);
    let world = rotate_y(s.position, inst.pos_heading.w) + inst.pos_heading.xyz;
    var out: HumanVarying;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = rotate_y(s.normal, inst.pos_heading.w);
    out.uv = m.uv;
    out.ids = vec4<u32>(inst.data.y, inst.data.w, inst.data.z, 0u);
    return out;
}

@vertex
fn vs_shadow(m: MeshVertex, inst: Instance) -> @builtin(position) vec4<f32> {
    let s = skin(inst.data.x, m.position, m.normal, m.joints, m.weights);
    let world = rotate_y(s.position, inst.pos_heading.w) + inst.pos_heading.xyz;
    return frame.light_view_proj * vec4<f32>(world, 1.0);
}

@fragment
fn fs_main(v: HumanVarying) -> @location(0) vec4<f32> {
    return shade_human(v, normalize(v.normal), v.uv);
}
