// Occlusion-boundary marking and pixel classes (thesis Sec 4.4.3); the same steps as the CPU
// reference in crates/dr/src/boundary.rs, whose doc comment defines them.
// `edges_main`: one thread per mesh edge; visible silhouette edges atomically record their id in the
// pixels of their footprint. `classify_main`: one thread per pixel; writes the packed output
// [tri, b0, b1, b2, depth, meta] with meta = boundary | class << 1 | blocked << 3.

struct Params {
    width: u32,
    height: u32,
    num_edges: u32,
    groups_x: u32,
    tolerance: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

const NO_FACE: u32 = 0xffffffffu;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> verts: array<f32>;
@group(0) @binding(2) var<storage, read> faces: array<u32>;
// [v0, v1, face_a, face_b]
@group(0) @binding(3) var<storage, read> edges: array<vec4<u32>>;
@group(0) @binding(4) var tri_tex: texture_2d<u32>;
@group(0) @binding(5) var bary_depth_tex: texture_2d<f32>;
// Per pixel [max(edge + 1), max(!edge)]; zero = no visible edge.
@group(0) @binding(6) var<storage, read_write> marks: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> out: array<u32>;

fn vert(v: u32) -> vec3<f32> {
    return vec3<f32>(verts[3u * v], verts[3u * v + 1u], verts[3u * v + 2u]);
}

// Sign of the projected, y-down signed area of face f.
fn winding(f: u32) -> i32 {
    let p0 = vert(faces[3u * f]);
    let p1 = vert(faces[3u * f + 1u]);
    let p2 = vert(faces[3u * f + 2u]);
    let area = (p1.x - p0.x) * (p2.y - p0.y) - (p1.y - p0.y) * (p2.x - p0.x);
    return i32(area > 0.0) - i32(area < 0.0);
}

fn inside(q: vec2<i32>) -> bool {
    return q.x >= 0 && q.y >= 0 && q.x < i32(params.width) && q.y < i32(params.height);
}

fn tri_at(q: vec2<i32>) -> u32 {
    return textureLoad(tri_tex, q, 0).x;
}

// True when pixel q shows a surface clearly in front of edge (fa, fb) at depth z.
fn hides(q: vec2<i32>, fa: u32, fb: u32, z: f32) -> bool {
    let t = tri_at(q);
    return t != 0u && t - 1u != fa && t - 1u != fb
        && textureLoad(bary_depth_tex, q, 0).w < z * (1.0 - params.tolerance);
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
    let e = gid.x + gid.y * params.groups_x * 64u;
    if e >= params.num_edges {
        return;
    }
    let edge = edges[e];
    if edge.w != NO_FACE && winding(edge.z) == winding(edge.w) {
        return;
    }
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

fn edge_hi(q: vec2<i32>) -> u32 {
    return atomicLoad(&marks[2u * (u32(q.y) * params.width + u32(q.x))]);
}

fn neighbour(q: vec2<i32>, k: u32) -> vec2<i32> {
    switch k {
        case 0u: { return q + vec2<i32>(-1, 0); }
        case 1u: { return q + vec2<i32>(1, 0); }
        case 2u: { return q + vec2<i32>(0, -1); }
        default: { return q + vec2<i32>(0, 1); }
    }
}

fn is_boundary(q: vec2<i32>) -> bool {
    if edge_hi(q) != 0u {
        return true;
    }
    let bg = tri_at(q) == 0u;
    for (var k = 0u; k < 4u; k++) {
        let n = neighbour(q, k);
        if inside(n) && (tri_at(n) == 0u) != bg {
            return true;
        }
    }
    return false;
}

fn shares_vertex(a: u32, b: u32) -> bool {
    let ea = edges[a];
    let eb = edges[b];
    return ea.x == eb.x || ea.x == eb.y || ea.y == eb.x || ea.y == eb.y;
}

@compute @workgroup_size(8, 8)
fn classify_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if gid.x >= params.width || gid.y >= params.height {
        return;
    }
    let q = vec2<i32>(gid.xy);
    let p = gid.y * params.width + gid.x;
    let tri = tri_at(q);
    let boundary = is_boundary(q);
    var cls = 0u;
    if boundary {
        let hi = atomicLoad(&marks[2u * p]);
        let lo = ~atomicLoad(&marks[2u * p + 1u]);
        cls = 2u;
        if hi != 0u && hi - 1u != lo && !shares_vertex(hi - 1u, lo) {
            cls = 3u;
        }
    } else if tri != 0u {
        cls = 1u;
    }
    var blocked = 0u;
    for (var k = 0u; k < 4u; k++) {
        let n = neighbour(q, k);
        if !inside(n) || (!boundary && is_boundary(n)) {
            blocked |= 1u << k;
        }
    }
    var bd = vec4<f32>(0.0);
    var depth = 0x7f800000u; // +infinity
    if tri != 0u {
        bd = textureLoad(bary_depth_tex, q, 0);
        depth = bitcast<u32>(bd.w);
    }
    let o = 6u * p;
    out[o] = tri;
    out[o + 1u] = bitcast<u32>(bd.x);
    out[o + 2u] = bitcast<u32>(bd.y);
    out[o + 3u] = bitcast<u32>(bd.z);
    out[o + 4u] = depth;
    out[o + 5u] = u32(boundary) | (cls << 1u) | (blocked << 3u);
}
