// Copies the offscreen frame onto a window's surface texel for texel (a full-screen
// triangle; the surface view is sRGB, so linear values are encoded exactly once).

@group(0) @binding(0) var frame_colour: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(frame_colour));
    let texel = clamp(vec2<i32>(p.xy), vec2<i32>(0), size - 1);
    return textureLoad(frame_colour, texel, 0);
}
