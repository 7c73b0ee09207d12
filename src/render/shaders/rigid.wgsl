// Rigid humans (and deformable ones skinned by the compute pre-pass): positions and normals
// read from a storage buffer of pre-deformed vertices, `instance.data` = the keyframe's first
// vertex; texture coordinates and indices are the mesh's, shared by every keyframe (book
// Algorithm 7.6).

struct DeformedVertex {
    position: vec4<f32>,
    normal: vec4<f32>,
};

@group(1) @binding(0) var<storage, read> deformed: array<DeformedVertex>;

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @location(2) uv: vec2<f32>, inst: Instance) -> HumanVarying {
    let d = deformed[inst.data.x + vi];
    let world = rotate_y(d.position.xyz, inst.pos_heading.w) + inst.pos_heading.xyz;
    var out: HumanVarying;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.normal = rotate_y(d.normal.xyz, inst.pos_heading.w);
    out.uv = uv;
    out.ids = vec4<u32>(inst.data.y, inst.data.w, inst.data.z, 0u);
    return out;
}

@vertex
fn vs_shadow(@builtin(vertex_index) vi: u32, inst: Instance) -> @builtin(position) vec4<f32> {
    let d = deformed[inst.data.x + vi];
    let world = rotate_y(d.position.xyz, inst.pos_heading.w) + inst.pos_heading.xyz;
    return frame.light_view_proj * vec4<f32>(world, 1.0);
}

@fragment
fn fs_main(v: HumanVarying) -> @location(0) vec4<f32> {
    return shade_human(v, normalize(v.normal), v.uv);
}
