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

// A key light from `u.light` and a soft fill from the front; skin albedo.
// The head is an open surface (mouth, eye and neck openings; the triangles
// wound counter-clockwise seen from outside), so what is seen through an
// opening is its inside: drawn dark and unlit, as the xtask's photos draw it.
// Lit with the normal flipped, it showed as bands of skin between the lips
// and in the eyes.
@fragment fn fs_mesh(i: MeshOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if (!front) { return vec4<f32>(0.235, 0.137, 0.137, 1.0); }
    let n = normalize(i.normal);
    let key = max(dot(n, normalize(u.light.xyz)), 0.0);
    let fill = max(dot(n, vec3<f32>(0.0, 0.3, 1.0)), 0.0);
    let skin = vec3<f32>(0.86, 0.72, 0.63);
    return vec4<f32>(skin * (0.22 + 0.6 * key + 0.18 * fill), 1.0);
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
