// Shared by every crowd and static pipeline: the frame uniform, the human tables, lighting with
// the sun's shadow (PCF with a rotated Poisson disk), appearance colouring.

struct Frame {
    view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    eye: vec4<f32>,          // xyz camera, w time
    sun_dir: vec4<f32>,      // towards the sun; w: 1 = shadows on
    sun_colour: vec4<f32>,   // w: PCF samples
    fill0_dir: vec4<f32>,
    fill0_colour: vec4<f32>,
    fill1_dir: vec4<f32>,
    fill1_colour: vec4<f32>,
    ambient: vec4<f32>,      // w: one shadow-map texel in light uv
    params: vec4<f32>,       // x: LOD debug colouring, y: impostor azimuths, z: elevations, w: PCF radius (texels)
    elevations: vec4<f32>,   // impostor view elevations, radians
    shadow_bias: vec4<f32>,  // x: constant, y: slope, z: 1 = procedural ground detail
};

struct Appearance {
    colours: array<vec4<f32>, 5>,
    pattern: vec4<f32>,        // x kind (0 plain, 1 stripes, 2 checks), y region, z period
    pattern_colour: vec4<f32>,
};

struct TemplateInfo {
    impostor: vec4<f32>,       // x centre height, y half width, z half height
    counts: vec4<u32>,         // x joints, y rigid vertices
    accessory_colours: array<vec4<f32>, 8>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;
@group(0) @binding(3) var<storage, read> appearances: array<Appearance>;
@group(0) @binding(4) var segmentation: texture_2d_array<u32>;
@group(0) @binding(5) var<storage, read> templates: array<TemplateInfo>;

struct Instance {
    @location(8) pos_heading: vec4<f32>,
    @location(9) data: vec4<u32>,   // x data, y appearance, z level, w template
};

fn rotate_y(v: vec3<f32>, heading: f32) -> vec3<f32> {
    let c = cos(heading);
    let s = sin(heading);
    return vec3<f32>(c * v.x + s * v.z, v.y, -s * v.x + c * v.z);
}

fn quat_rotate(q: vec4<f32>, v: vec3<f32>) -> vec3<f32> {
    let t = 2.0 * cross(q.xyz, v);
    return v + q.w * t + cross(q.xyz, t);
}

const POISSON: array<vec2<f32>, 16> = array<vec2<f32>, 16>(
    vec2<f32>(-0.94201624, -0.39906216), vec2<f32>(0.94558609, -0.76890725),
    vec2<f32>(-0.09418410, -0.92938870), vec2<f32>(0.34495938, 0.29387760),
    vec2<f32>(-0.91588581, 0.45771432), vec2<f32>(-0.81544232, -0.87912464),
    vec2<f32>(-0.38277543, 0.27676845), vec2<f32>(0.97484398, 0.75648379),
    vec2<f32>(0.44323325, -0.97511554), vec2<f32>(0.53742981, -0.47373420),
    vec2<f32>(-0.26496911, -0.41893023), vec2<f32>(0.79197514, 0.19090188),
    vec2<f32>(-0.24188840, 0.99706507), vec2<f32>(-0.81409955, 0.91437590),
    vec2<f32>(0.19984126, 0.78641367), vec2<f32>(0.14383161, -0.14100790),
);

fn hash12(p: vec2<f32>) -> f32 {
    var p3 = fract(vec3<f32>(p.xyx) * 0.1031);
    p3 += dot(p3, p3.yzx + 33.33);
    return fract((p3.x + p3.y) * p3.z);
}

// Fraction of the sun that reaches `world` (1 lit, 0 shadowed). Percentage-closer filtering
// over `samples` points of a Poisson disk rotated by a per-pixel random angle (stochastic
// sampling: the banding of a fixed kernel becomes fine noise).
fn sun_visibility(world: vec3<f32>, normal: vec3<f32>, frag: vec2<f32>) -> f32 {
    if frame.sun_dir.w < 0.5 {
        return 1.0;
    }
    let ndl = clamp(dot(normal, frame.sun_dir.xyz), 0.0, 1.0);
    let clip = frame.light_view_proj * vec4<f32>(world, 1.0);
    let ndc = clip.xyz / clip.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || ndc.z > 1.0 {
        return 1.0;
    }
    let slope = sqrt(max(1.0 - ndl * ndl, 0.0)) / max(ndl, 0.05);
    let depth = ndc.z - frame.shadow_bias.x - frame.shadow_bias.y * min(slope, 10.0);
    let n = u32(frame.sun_colour.w);
    if n <= 1u {
        return textureSampleCompareLevel(shadow_map, shadow_sampler, uv, depth);
    }
    let angle = 6.2831853 * hash12(frag);
    let rot = mat2x2<f32>(cos(angle), sin(angle), -sin(angle), cos(angle));
    let radius = frame.params.w * frame.ambient.w;
    var lit = 0.0;
    for (var i = 0u; i < min(n, 16u); i++) {
        let o = rot * POISSON[i] * radius;
        lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + o, depth);
    }
    return lit / f32(min(n, 16u));
}

fn lighting(world: vec3<f32>, n: vec3<f32>, frag: vec2<f32>) -> vec3<f32> {
    let sun = max(dot(n, frame.sun_dir.xyz), 0.0) * sun_visibility(world, n, frag);
    let f0 = max(dot(n, frame.fill0_dir.xyz), 0.0);
    let f1 = max(dot(n, frame.fill1_dir.xyz), 0.0);
    return frame.ambient.xyz + sun * frame.sun_colour.xyz + f0 * frame.fill0_colour.xyz + f1 * frame.fill1_colour.xyz;
}

// Colour of a human's surface at body UV `uv`: region from the template's segmentation map,
// colour and pattern from the appearance set (the same rule as `AppearanceSet::texel`).
fn human_albedo(tmpl: u32, appearance: u32, uv: vec2<f32>) -> vec3<f32> {
    // Accessory vertices carry u = −1 − mount: their own colour, not the body's map.
    if uv.x < 0.0 {
        return templates[tmpl].accessory_colours[min(u32(-uv.x - 0.5), 7u)].xyz;
    }
    let size = vec2<i32>(textureDimensions(segmentation).xy);
    let texel = clamp(vec2<i32>(floor(uv * vec2<f32>(size))), vec2<i32>(0), size - 1);
    let region = textureLoad(segmentation, texel, i32(tmpl), 0).r;
    let a = appearances[appearance];
    let base = a.colours[min(region, 4u)].xyz;
    let kind = u32(a.pattern.x);
    if kind == 0u || u32(a.pattern.y) != region {
        return base;
    }
    let period = a.pattern.z;
    if kind == 1u {
        if fract(uv.y * period) < 0.5 { return a.pattern_colour.xyz; }
        return base;
    }
    let c = floor(uv.x * period) + floor(uv.y * period);
    if c - 2.0 * floor(c / 2.0) < 1.0 { return a.pattern_colour.xyz; }
    return base;
}

// The book's Fig. 7.5: deformable LODs in shades of blue, rigid red, impostors green.
fn lod_tint(level: u32, colour: vec3<f32>) -> vec3<f32> {
    if frame.params.x < 0.5 {
        return colour;
    }
    var tint = vec3<f32>(0.2, 0.9, 0.2);
    if level < 4u {
        tint = mix(vec3<f32>(0.3, 0.5, 1.0), vec3<f32>(0.1, 0.1, 0.6), f32(level) / 3.0);
    } else if level == 4u {
        tint = vec3<f32>(0.95, 0.2, 0.15);
    }
    return mix(colour, tint, 0.7);
}
