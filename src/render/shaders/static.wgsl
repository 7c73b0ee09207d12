// Ground patches and static objects (buildings, benches, lamps, trees): instanced unit meshes
// with a model matrix, a colour and a material; grounds get procedural textures.

struct StaticVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct StaticInstance {
    @location(8) c0: vec4<f32>,
    @location(9) c1: vec4<f32>,
    @location(10) c2: vec4<f32>,
    @location(11) c3: vec4<f32>,
    @location(12) colour: vec4<f32>,   // rgb, w material (0 plain, 1 cobblestone, 2 asphalt, 3 grass, 4 paving)
};

struct StaticVarying {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) colour: vec4<f32>,
};

@vertex
fn vs_main(v: StaticVertex, i: StaticInstance) -> StaticVarying {
    let m = mat4x4<f32>(i.c0, i.c1, i.c2, i.c3);
    let world = (m * vec4<f32>(v.position, 1.0)).xyz;
    var out: StaticVarying;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    // Unit meshes are only scaled along axes, so the inverse-transpose is a per-axis division.
    let inv_scale = vec3<f32>(1.0 / max(dot(i.c0.xyz, i.c0.xyz), 1e-12), 1.0 / max(dot(i.c1.xyz, i.c1.xyz), 1e-12), 1.0 / max(dot(i.c2.xyz, i.c2.xyz), 1e-12));
    out.normal = normalize((m * vec4<f32>(v.normal * inv_scale, 0.0)).xyz);
    out.colour = i.colour;
    return out;
}

@vertex
fn vs_shadow(v: StaticVertex, i: StaticInstance) -> @builtin(position) vec4<f32> {
    let m = mat4x4<f32>(i.c0, i.c1, i.c2, i.c3);
    return frame.light_view_proj * (m * vec4<f32>(v.position, 1.0));
}

fn value_noise(p: vec2<f32>) -> f32 {
    let i = floor(p);
    let f = fract(p);
    let u = f * f * (3.0 - 2.0 * f);
    return mix(mix(hash12(i), hash12(i + vec2<f32>(1.0, 0.0)), u.x),
               mix(hash12(i + vec2<f32>(0.0, 1.0)), hash12(i + vec2<f32>(1.0, 1.0)), u.x), u.y);
}

fn ground_albedo(material: u32, base: vec3<f32>, p: vec2<f32>) -> vec3<f32> {
    if material == 1u {
        // Cobblestone: offset rows of rounded stones with dark joints.
        let row = floor(p.y / 0.18);
        let q = vec2<f32>(p.x / 0.22 + 0.5 * (row - 2.0 * floor(row / 2.0)), p.y / 0.18);
        let f = abs(fract(q) - 0.5) * 2.0;
        let joint = smoothstep(0.78, 0.95, max(f.x, f.y));
        let stone = 0.8 + 0.4 * hash12(floor(q));
        return base * stone * (1.0 - 0.6 * joint);
    }
    if material == 2u {
        // Asphalt: fine grain.
        return base * (0.85 + 0.3 * value_noise(p * 40.0));
    }
    if material == 3u {
        // Grass: blades at two scales.
        return base * (0.7 + 0.3 * value_noise(p * 3.0) + 0.25 * value_noise(p * 37.0));
    }
    if material == 4u {
        // Paving slabs, 0.6 m.
        let f = abs(fract(p / 0.6) - 0.5) * 2.0;
        return base * (0.9 + 0.1 * hash12(floor(p / 0.6))) * (1.0 - 0.35 * smoothstep(0.93, 0.98, max(f.x, f.y)));
    }
    return base;
}

@fragment
fn fs_main(v: StaticVarying) -> @location(0) vec4<f32> {
    // Ground detail off (frame.shadow_bias.z = 0): every material is drawn plain.
    let material = select(0u, u32(v.colour.w), frame.shadow_bias.z > 0.5);
    let albedo = ground_albedo(material, v.colour.xyz, v.world.xz);
    let n = normalize(v.normal);
    return vec4<f32>(albedo * lighting(v.world, n, v.clip.xy), 1.0);
}
