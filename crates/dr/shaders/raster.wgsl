// Rasterisation pass: per pixel the triangle id, perspective-correct barycentrics and camera depth
// as [tri, b0, b1, depth] (f32 bits; b2 = 1 − b0 − b1).
// Non-indexed draw over `faces` (flattened): vertex_index / 3 is the face. Vertices are projected
// pixels (pixel (i, j) centred at (i, j)) with camera depth z; clip w = z and the depth buffer holds
// near / z (reversed: larger is nearer). The fragment stage recomputes barycentrics from the exact
// vertex positions (hardware interpolation would use positions snapped to the subpixel grid, off by
// up to ~1e-3 on small triangles): 2D edge functions at the pixel centre, weighted by 1/z.

struct Params {
    width: f32,
    height: f32,
    near: f32,
    _pad: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> verts: array<f32>;
@group(0) @binding(2) var<storage, read> faces: array<u32>;

fn vert(v: u32) -> vec3<f32> {
    return vec3<f32>(verts[3u * v], verts[3u * v + 1u], verts[3u * v + 2u]);
}

struct VsOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) @interpolate(flat) tri: u32,
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> VsOut {
    let p = vert(faces[vi]);
    let ndc = vec2<f32>(2.0 * (p.x + 0.5) / params.width - 1.0, 1.0 - 2.0 * (p.y + 0.5) / params.height);
    return VsOut(vec4<f32>(ndc * p.z, params.near, p.z), vi / 3u + 1u);
}

fn cross2(a: vec2<f32>, b: vec2<f32>) -> f32 {
    return a.x * b.y - a.y * b.x;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<u32> {
    let f = in.tri - 1u;
    let p0 = vert(faces[3u * f]);
    let p1 = vert(faces[3u * f + 1u]);
    let p2 = vert(faces[3u * f + 2u]);
    let x = in.pos.xy - vec2<f32>(0.5);
    // Twice the signed areas opposite each corner (all share the triangle's sign inside it).
    let e = vec3<f32>(cross2(p1.xy - x, p2.xy - x), cross2(p2.xy - x, p0.xy - x), cross2(p0.xy - x, p1.xy - x));
    let w = e / vec3<f32>(p0.z, p1.z, p2.z);
    let s = w.x + w.y + w.z;
    let b = w / s;
    return vec4<u32>(in.tri, bitcast<u32>(b.x), bitcast<u32>(b.y), bitcast<u32>((e.x + e.y + e.z) / s));
}
