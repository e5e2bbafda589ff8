// Occlusion-boundary marking and pixel classes (thesis Sec 4.4.3); the same steps as the CPU
// reference in crates/dr/src/boundary.rs, whose doc comment defines them. The per-pixel passes run
// over `region` only (the faces' bounding box with a margin, see RasterInput::active_region): outside
// it every pixel is plain background. The raster pass's output is read from a storage-buffer copy of
// that region (`raster`, rows `params.pitch` texels apart): texture loads are several times slower
// than buffer loads on software adapters such as lavapipe. `out` covers the region too.
// `edges_main`: one thread per silhouette edge (selected on the CPU, see silhouette_edges); where
// visible, it atomically records its id in the pixels of its footprint. `boundary_main`: one thread per pixel; stores boundary | class << 1 in
// `flags`. `classify_main`: one thread per pixel; adds the blocked bits from the neighbours' flags
// and writes the packed output [tri | meta << 25, b0, b1] with meta = boundary | class << 1 |
// blocked << 3 (b2 = 1 − b0 − b1 and depth = Σ b_k z_k are left to the reader).

struct Params {
    width: u32,
    height: u32,
    num_edges: u32,
    groups_x: u32,
    tolerance: f32,
    pitch: u32,
    region_x: u32,
    region_y: u32,
    region_w: u32,
    region_h: u32,
    _pad0: u32,
    _pad1: u32,
}


@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> verts: array<f32>;
// Indices into `edges` of the silhouette edges (`params.num_edges` of them).
@group(0) @binding(2) var<storage, read> silhouette: array<u32>;
// [v0, v1, face_a, face_b]
@group(0) @binding(3) var<storage, read> edges: array<vec4<u32>>;
// Per pixel [tri, b0, b1, depth] (f32 bits) of shaders/raster.wgsl.
@group(0) @binding(4) var<storage, read> raster: array<vec4<u32>>;
// Per pixel [max(edge + 1), max(!edge)]; zero = no visible edge.
@group(0) @binding(6) var<storage, read_write> marks: array<atomic<u32>>;
// Per region pixel (row-major in the region) the packed output.
@group(0) @binding(7) var<storage, read_write> out: array<u32>;
// Per image pixel boundary | class << 1 (written inside the region only).
@group(0) @binding(8) var<storage, read_write> flags: array<u32>;

// Bit position of meta in the first output word; triangle ids are below it.
const META_SHIFT: u32 = 25u;

fn vert(v: u32) -> vec3<f32> {
    return vec3<f32>(verts[3u * v], verts[3u * v + 1u], verts[3u * v + 2u]);
}

fn inside(q: vec2<i32>) -> bool {
    return q.x >= 0 && q.y >= 0 && q.x < i32(params.width) && q.y < i32(params.height);
}

fn in_region(q: vec2<i32>) -> bool {
    let r = vec2<i32>(q.x - i32(params.region_x), q.y - i32(params.region_y));
    return r.x >= 0 && r.y >= 0 && r.x < i32(params.region_w) && r.y < i32(params.region_h);
}

// The raster texel at q; zero (background) outside the region.
fn raster_at(q: vec2<i32>) -> vec4<u32> {
    if !in_region(q) {
        return vec4<u32>(0u);
    }
    return raster[(u32(q.y) - params.region_y) * params.pitch + u32(q.x) - params.region_x];
}

fn tri_at(q: vec2<i32>) -> u32 {
    return raster_at(q).x;
}

// True when pixel q shows a surface clearly in front of edge (fa, fb) at depth z.
fn hides(q: vec2<i32>, fa: u32, fb: u32, z: f32) -> bool {
    let r = raster_at(q);
    return r.x != 0u && r.x - 1u != fa && r.x - 1u != fb
        && bitcast<f32>(r.w) < z * (1.0 - params.tolerance);
}

fn mark(q: vec2<i32>, e: u32) {
    if inside(q) {
        let p = 2u * (u32(q.y) * params.width + u32(q.x));
        atomicMax(&marks[p], e + 1u);
        atomicMax(&marks[p + 1u], ~e);
    }
}

@compute @workgroup_size(64)
fn edges_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let k = gid.x + gid.y * params.groups_x * 64u;
    if k >= params.num_edges {
        return;
    }
    let e = silhouette[k];
    let edge = edges[e];
    let p = vert(edge.x);
    let q = vert(edge.y);
    let d = q.xy - p.xy;
    let x_major = abs(d.x) >= abs(d.y);
    var pa = p.y; var pb = p.x; var qa = q.y; var da = d.y; var db = d.x;
    var major = params.height; var minor = params.width;
    if x_major {
        pa = p.x; pb = p.y; qa = q.x; da = d.x; db = d.y;
        major = params.width; minor = params.height;
    }
    let lo = max(floor(min(pa, qa) + 0.5), 0.0);
    let hi = min(floor(max(pa, qa) + 0.5), f32(major) - 1.0);
    if lo > hi {
        return;
    }
    for (var a = i32(lo); a <= i32(hi); a++) {
        var t = 0.0;
        if da != 0.0 {
            t = clamp((f32(a) - pa) / da, 0.0, 1.0);
        }
        let b = i32(clamp(floor(pb + t * db), -2.0, f32(minor)));
        let z = 1.0 / ((1.0 - t) / p.z + t / q.z);
        var q0 = vec2<i32>(b, a);
        var q1 = vec2<i32>(b + 1, a);
        if x_major {
            q0 = vec2<i32>(a, b);
            q1 = vec2<i32>(a, b + 1);
        }
        let visible = (inside(q0) && !hides(q0, edge.z, edge.w, z))
            || (inside(q1) && !hides(q1, edge.z, edge.w, z));
        if visible {
            mark(q0, e);
            mark(q1, e);
        }
    }
}

fn neighbour(q: vec2<i32>, k: u32) -> vec2<i32> {
    switch k {
        case 0u: { return q + vec2<i32>(-1, 0); }
        case 1u: { return q + vec2<i32>(1, 0); }
        case 2u: { return q + vec2<i32>(0, -1); }
        default: { return q + vec2<i32>(0, 1); }
    }
}

fn shares_vertex(a: u32, b: u32) -> bool {
    let ea = edges[a];
    let eb = edges[b];
    return ea.x == eb.x || ea.x == eb.y || ea.y == eb.x || ea.y == eb.y;
}

// The pixel of invocation gid in the region, or (-1, -1) beyond it.
fn region_pixel(gid: vec3<u32>) -> vec2<i32> {
    if gid.x >= params.region_w || gid.y >= params.region_h {
        return vec2<i32>(-1);
    }
    return vec2<i32>(gid.xy + vec2<u32>(params.region_x, params.region_y));
}

@compute @workgroup_size(8, 8)
fn boundary_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let q = region_pixel(gid);
    if q.x < 0 {
        return;
    }
    let p = u32(q.y) * params.width + u32(q.x);
    let hi = atomicLoad(&marks[2u * p]);
    let bg = tri_at(q) == 0u;
    var boundary = hi != 0u;
    for (var k = 0u; k < 4u && !boundary; k++) {
        let n = neighbour(q, k);
        boundary = inside(n) && (tri_at(n) == 0u) != bg;
    }
    var cls = select(1u, 0u, bg);
    if boundary {
        let lo = ~atomicLoad(&marks[2u * p + 1u]);
        cls = 2u;
        if hi != 0u && hi - 1u != lo && !shares_vertex(hi - 1u, lo) {
            cls = 3u;
        }
    }
    flags[p] = u32(boundary) | (cls << 1u);
}

// True when pixel n (inside the image) is a boundary pixel; those outside the region are not.
fn flagged(n: vec2<i32>) -> bool {
    return in_region(n) && (flags[u32(n.y) * params.width + u32(n.x)] & 1u) != 0u;
}

@compute @workgroup_size(8, 8)
fn classify_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let q = region_pixel(gid);
    if q.x < 0 {
        return;
    }
    let f = flags[u32(q.y) * params.width + u32(q.x)];
    let boundary = (f & 1u) != 0u;
    var blocked = 0u;
    for (var k = 0u; k < 4u; k++) {
        let n = neighbour(q, k);
        if !inside(n) || (!boundary && flagged(n)) {
            blocked |= 1u << k;
        }
    }
    let r = raster_at(q);
    let o = 3u * (gid.y * params.region_w + gid.x);
    out[o] = r.x | ((f | (blocked << 3u)) << META_SHIFT);
    out[o + 1u] = r.y;
    out[o + 2u] = r.z;
}
