// Compute-skinning pre-pass: the alternative to skinning in the vertex shader. One invocation
// per vertex and instance writes the deformed vertex; the rigid pipeline then draws it.

struct MeshVertexData {
    position: vec4<f32>,
    normal: vec4<f32>,
    joints: vec4<u32>,
    weights: vec4<f32>,
};

struct Job {
    palette_base: u32,
    output_base: u32,
    vertex_count: u32,
    pad: u32,
};

@group(0) @binding(0) var<storage, read> palette: array<Joint>;
@group(0) @binding(1) var<storage, read> mesh: array<MeshVertexData>;
@group(0) @binding(2) var<storage, read> jobs: array<Job>;
@group(0) @binding(3) var<storage, read_write> deformed: array<vec4<f32>>;

fn quat_rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let t = 2.0 * cross(q.xyz, v);
    return v + q.w * t + cross(q.xyz, t);
}

@compute @workgroup_size(64)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    let job = jobs[id.y];
    if id.x >= job.vertex_count {
        return;
    }
    let m = mesh[id.x];
    let s = skin(job.palette_base, m.position.xyz, m.normal.xyz, m.joints, m.weights);
    let o = 2u * (job.output_base + id.x);
    deformed[o] = vec4<f32>(s.position, 1.0);
    deformed[o + 1u] = vec4<f32>(s.normal, 0.0);
}
