// The 3D view (viewport.rs): a lit mesh into an own colour + depth target,
// then that target copied into egui's render pass.

struct Uniforms { view_proj: mat4x4<f32>, light: vec4<f32> };
@group(0) @binding(0) var<uniform> u: Uniforms;

struct MeshOut { @builtin(position) position: vec4<f32>, @location(0) normal: vec3<f32> };

@vertex fn vs_mesh(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> MeshOut {
    var o: MeshOut;
    o.position = u.view_proj * vec4<f32>(p, 1.0);
    o.normal = n;
    return o;
}

// A key light from `u.light` and a soft fill from the front, on an albedo
// of sRGB values (the target holds them as they are shown).
fn shading(n: vec3<f32>) -> f32 {
    let key = max(dot(n, normalize(u.light.xyz)), 0.0);
    let fill = max(dot(n, vec3<f32>(0.0, 0.3, 1.0)), 0.0);
    return 0.22 + 0.6 * key + 0.18 * fill;
}

// The head is an open surface (mouth, eye and neck openings; the triangles
// wound counter-clockwise seen from outside), so what is seen through an
// opening is its inside: drawn dark and unlit, as the xtask's photos draw it.
// Lit with the normal flipped, it showed as bands of skin between the lips
// and in the eyes.
const INSIDE: vec4<f32> = vec4<f32>(0.235, 0.137, 0.137, 1.0);

// The grey head: one skin albedo.
@fragment fn fs_mesh(i: MeshOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if (!front) { return INSIDE; }
    let skin = vec3<f32>(0.86, 0.72, 0.63);
    return vec4<f32>(skin * shading(normalize(i.normal)), 1.0);
}

// The textured head (viewport.rs `Skin`): the texture's colour, sampled in
// linear light from its sRGB texels and back to sRGB, as the albedo.
@group(1) @binding(0) var skin: texture_2d<f32>;
@group(1) @binding(1) var skin_sampler: sampler;

struct SkinOut {
    @builtin(position) position: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) uv: vec2<f32>,
};

@vertex fn vs_skin(
    @location(0) p: vec3<f32>,
    @location(1) n: vec3<f32>,
    @location(2) uv: vec2<f32>,
) -> SkinOut {
    var o: SkinOut;
    o.position = u.view_proj * vec4<f32>(p, 1.0);
    o.normal = n;
    o.uv = uv;
    return o;
}

fn srgb_of_linear(v: vec3<f32>) -> vec3<f32> {
    let low = v * 12.92;
    let high = 1.055 * pow(v, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, v <= vec3<f32>(0.0031308));
}

@fragment fn fs_skin(i: SkinOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Sampled before the branch: derivatives need uniform control flow.
    let albedo = srgb_of_linear(textureSample(skin, skin_sampler, i.uv).rgb);
    if (!front) { return INSIDE; }
    return vec4<f32>(albedo * shading(normalize(i.normal)), 1.0);
}

@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var linear: sampler;

struct BlitOut { @builtin(position) position: vec4<f32>, @location(0) uv: vec2<f32> };

// One triangle that covers the viewport egui set for the callback.
@vertex fn vs_blit(@builtin(vertex_index) i: u32) -> BlitOut {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var o: BlitOut;
    o.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    o.uv = uv;
    return o;
}

@fragment fn fs_blit(i: BlitOut) -> @location(0) vec4<f32> {
    return textureSample(image, linear, i.uv);
}
