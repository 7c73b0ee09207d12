// Debug overlay (book Fig. 7.10, right): patch borders and trajectories as coloured lines,
// depth-tested against the scene, drawn after it in the main pass.

struct LineVertex {
    @location(0) position: vec4<f32>,
    @location(1) colour: vec4<f32>,
};

struct LineVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

@vertex
fn vs_main(v: LineVertex) -> LineVarying {
    var out: LineVarying;
    out.clip = frame.view_proj * vec4<f32>(v.position.xyz, 1.0);
    out.colour = v.colour;
    return out;
}

@fragment
fn fs_main(v: LineVarying) -> @location(0) vec4<f32> {
    return v.colour;
}
