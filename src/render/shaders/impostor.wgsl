// Impostors (book 7.2.4): a quad perpendicular to the nearest baked view, textured from that
// view's cell of the keyframe's normal and UV atlases; shaded with the stored normal and
// coloured through the UV map with the human's own appearance set. The shadow pass draws the
// quad of the view nearest the sun, so impostors cast shadows too.

@group(1) @binding(0) var normal_atlas: texture_2d_array<f32>;
@group(1) @binding(1) var uv_atlas: texture_2d_array<f32>;

struct ImpostorVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) cell_uv: vec2<f32>,
    @location(2) @interpolate(flat) ids: vec4<u32>,   // appearance, template, level, layer
    @location(3) @interpolate(flat) view: vec2<u32>,  // azimuth, elevation
    @location(4) @interpolate(flat) heading: f32,
};

// The baked view nearest to `dir` (character space, from the character to the eye), as
// `ViewLayout::view_for` picks it.
fn nearest_view(dir: vec3<f32>) -> vec2<u32> {
    let azimuths = u32(frame.params.y);
    let elevations = u32(frame.params.z);
    let d = normalize(dir);
    var az = 0u;
    let horizontal = sqrt(d.x * d.x + d.z * d.z);
    if horizontal > 1e-6 {
        let tau = 6.2831853;
        var a = atan2(d.x, d.z);
        if a < 0.0 { a += tau; }
        az = u32(round(a / (tau / f32(azimuths)))) % azimuths;
    }
    let el = asin(clamp(d.y, -1.0, 1.0));
    var best = 0u;
    var best_d = 1e9;
    for (var i = 0u; i < elevations; i++) {
        let e = abs(frame.elevations[i] - el);
        if e < best_d { best_d = e; best = i; }
    }
    return vec2<u32>(az, best);
}

fn view_direction(view: vec2<u32>) -> vec3<f32> {
    let az = f32(view.x) * 6.2831853 / frame.params.y;
    let el = frame.elevations[view.y];
    return vec3<f32>(cos(el) * sin(az), sin(el), cos(el) * cos(az));
}

fn impostor_vertex(vi: u32, inst: Instance, towards: vec3<f32>, view_proj: mat4x4<f32>) -> ImpostorVarying {
    let info = templates[inst.data.w].impostor;
    let heading = inst.pos_heading.w;
    let centre = inst.pos_heading.xyz + vec3<f32>(0.0, info.x, 0.0);
    // The direction to the eye (or the sun) in character space picks the view.
    let view = nearest_view(rotate_y(towards, -heading));
    let d = rotate_y(view_direction(view), heading);
    var right = cross(vec3<f32>(0.0, 1.0, 0.0), d);
    if length(right) < 1e-5 { right = rotate_y(vec3<f32>(1.0, 0.0, 0.0), heading); }
    right = normalize(right);
    let up = cross(d, right);
    let corner = vec2<f32>(f32(vi & 1u) * 2.0 - 1.0, f32((vi >> 1u) & 1u) * 2.0 - 1.0);
    let world = centre + right * corner.x * info.y + up * corner.y * info.z;
    var out: ImpostorVarying;
    out.clip = view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.cell_uv = vec2<f32>(corner.x * 0.5 + 0.5, 0.5 - corner.y * 0.5);
    out.ids = vec4<u32>(inst.data.y, inst.data.w, inst.data.z, inst.data.x);
    out.view = view;
    out.heading = heading;
    return out;
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, inst: Instance) -> ImpostorVarying {
    let towards = frame.eye.xyz - (inst.pos_heading.xyz + vec3<f32>(0.0, templates[inst.data.w].impostor.x, 0.0));
    return impostor_vertex(vi, inst, towards, frame.view_proj);
}

@vertex
fn vs_shadow(@builtin(vertex_index) vi: u32, inst: Instance) -> ImpostorVarying {
    return impostor_vertex(vi, inst, frame.sun_dir.xyz, frame.light_view_proj);
}

fn atlas_position(v: ImpostorVarying) -> vec2<f32> {
    let size = vec2<f32>(textureDimensions(normal_atlas).xy);
    let cell = size / vec2<f32>(frame.params.y, frame.params.z);
    return (vec2<f32>(v.view) + clamp(v.cell_uv, vec2<f32>(0.0), vec2<f32>(0.9999))) * cell;
}

@fragment
fn fs_main(v: ImpostorVarying) -> @location(0) vec4<f32> {
    // Nearest texel: filtering would blend normals and UVs across the silhouette's edge.
    let texel = vec2<i32>(floor(atlas_position(v)));
    let nrm = textureLoad(normal_atlas, texel, i32(v.ids.w), 0);
    if nrm.a < 0.5 {
        discard;
    }
    let uv = textureLoad(uv_atlas, texel, i32(v.ids.w), 0).xy;
    let n = rotate_y(normalize(nrm.xyz * 2.0 - 1.0), v.heading);
    let albedo = human_albedo(v.ids.y, v.ids.x, uv);
    let colour = albedo * lighting(v.world, n, v.clip.xy);
    return vec4<f32>(lod_tint(v.ids.z, colour), 1.0);
}

@fragment
fn fs_shadow(v: ImpostorVarying) {
    if textureLoad(normal_atlas, vec2<i32>(floor(atlas_position(v))), i32(v.ids.w), 0).a < 0.5 {
        discard;
    }
}
