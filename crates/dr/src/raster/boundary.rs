//! Occlusion-boundary pixels and pixel classes (thesis Sec 4.4.3), CPU reference.
//!
//! Definition (the GPU compute pass in `shaders/boundary.wgsl` implements the same steps in f32):
//! 1. A *silhouette edge* is a mesh edge whose two faces have opposite projected winding (one facing the
//!    camera, one facing away; an edge-on face has its own "zero" winding), or an edge with one face
//!    (open mesh border). Edges of more than two faces are split into consecutive face pairs.
//! 2. Each silhouette edge is walked along its major image axis: for every integer column (x-major) or
//!    row (y-major) between its rounded endpoints, the two pixels whose centres bracket the edge are its
//!    *footprint* there. The edge is *visible* at that step when one of the two pixels does not hide it:
//!    it is background, shows one of the edge's faces, or its depth is ≥ the edge's depth ×
//!    (1 − [`EDGE_DEPTH_TOLERANCE`]). Both pixels of a visible step become boundary pixels.
//! 3. Background neighbours: a pixel whose 4-neighbour differs in being background is a boundary pixel.
//! 4. A boundary pixel is [`PixelClass::ManyBoundary`] when the smallest and largest ids of the visible
//!    edges covering it are different edges that share no vertex (two separate boundaries meet), else
//!    [`PixelClass::InteriorBoundary`]; other pixels are `Interior` (geometry) or `Background`.
//! 5. `blocked` bits follow [`RasterBuffers::blocked`].

use glam::Vec3;
use rayon::prelude::*;

use super::{
    border_blocked, PixelClass, PixelRect, RasterBuffers, RasterInput, BLOCKED_DOWN, BLOCKED_LEFT,
    BLOCKED_RIGHT, BLOCKED_UP,
};

/// Relative depth margin by which a surface must be in front of a silhouette edge to hide it.
pub const EDGE_DEPTH_TOLERANCE: f32 = 1e-2;

/// Second face of an edge that has only one.
pub(crate) const NO_FACE: u32 = u32::MAX;

/// Unique mesh edges as `[v0, v1, face_a, face_b]` (`face_b` = `NO_FACE` on a border), sorted by vertices.
pub(crate) struct EdgeTable {
    pub edges: Vec<[u32; 4]>,
}

impl EdgeTable {
    /// Builds the table from faces; faces repeating a vertex index contribute no edges.
    pub fn new(faces: &[[u32; 3]]) -> Self {
        let mut half: Vec<(u32, u32, u32)> = faces
            .iter()
            .enumerate()
            .filter(|(_, f)| f[0] != f[1] && f[1] != f[2] && f[2] != f[0])
            .flat_map(|(fi, f)| {
                (0..3).map(move |k| {
                    let (a, b) = (f[k], f[(k + 1) % 3]);
                    (a.min(b), a.max(b), fi as u32)
                })
            })
            .collect();
        half.par_sort_unstable();
        let mut edges = Vec::with_capacity(half.len() / 2 + 1);
        for group in half.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
            let (a, b) = (group[0].0, group[0].1);
            if group.len() == 1 {
                edges.push([a, b, group[0].2, NO_FACE]);
            }
            edges.extend(group.windows(2).map(|w| [a, b, w[0].2, w[1].2]));
        }
        EdgeTable { edges }
    }
}

/// Sign (−1, 0, 1) of the projected, y-down signed area of a face.
fn winding(verts: &[Vec3], f: [u32; 3]) -> i32 {
    let [p0, p1, p2] = f.map(|v| verts[v as usize]);
    let area = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p1[1] - p0[1]) * (p2[0] - p0[0]);
    (area > 0.0) as i32 - (area < 0.0) as i32
}

/// Indices into `table` of the silhouette edges of `input` (step 1): edges whose faces have opposite
/// windings, or only one face. Shared by the CPU reference and the GPU pass (which gets the list).
pub(crate) fn silhouette_edges(input: &RasterInput, table: &EdgeTable) -> Vec<u32> {
    let windings: Vec<i8> = input
        .faces
        .par_iter()
        .with_min_len(4096)
        .map(|&f| winding(input.verts, f) as i8)
        .collect();
    let is_silhouette =
        |e: &[u32; 4]| e[3] == NO_FACE || windings[e[2] as usize] != windings[e[3] as usize];
    (0..table.edges.len() as u32)
        .into_par_iter()
        .with_min_len(4096)
        .filter(|&e| is_silhouette(&table.edges[e as usize]))
        .collect()
}

/// Walks one edge from `p` to `q` (x, y in pixels, z camera depth): for each integer position along its
/// major image axis between the rounded endpoints, calls `step` with the two pixels (column, row) whose
/// centres bracket the edge and the edge's perspective-correct depth there. Pixels may lie just outside
/// the image.
fn walk_edge(p: Vec3, q: Vec3, width: u32, height: u32, mut step: impl FnMut([[i32; 2]; 2], f32)) {
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let x_major = dx.abs() >= dy.abs();
    // Major/minor start, major end, major/minor delta, major/minor image extent.
    let (pa, pb, qa, da, db, major, minor) = if x_major {
        (p[0], p[1], q[0], dx, dy, width, height)
    } else {
        (p[1], p[0], q[1], dy, dx, height, width)
    };
    let lo = (pa.min(qa) + 0.5).floor().max(0.0);
    let hi = (pa.max(qa) + 0.5).floor().min(major as f32 - 1.0);
    if lo > hi {
        return;
    }
    for a in lo as i32..=hi as i32 {
        let t = if da != 0.0 {
            ((a as f32 - pa) / da).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let b = (pb + t * db).floor().clamp(-2.0, minor as f32) as i32;
        let z = 1.0 / ((1.0 - t) / p[2] + t / q[2]);
        step(
            if x_major {
                [[a, b], [a, b + 1]]
            } else {
                [[b, a], [b + 1, a]]
            },
            z,
        );
    }
}

/// Fills `boundary`, `class` and `blocked` of `buf` (whose `tri_id` and `depth` are set, and whose
/// other buffers are those of [`RasterBuffers::background`]) for `input`; `marks` is working memory.
pub(crate) fn classify_cpu(
    buf: &mut RasterBuffers,
    input: &RasterInput,
    table: &EdgeTable,
    marks: &mut Vec<[u32; 2]>,
) {
    let (w, h) = (buf.width as i32, buf.height as i32);
    let inside = |[i, j]: [i32; 2]| i >= 0 && j >= 0 && i < w && j < h;
    let at = |[i, j]: [i32; 2]| (j * w + i) as usize;

    // hi = max(edge + 1), lo = max(!edge): 0 means "no visible edge"; min edge = !lo.
    marks.clear();
    marks.resize(buf.len(), [0; 2]);
    for e in silhouette_edges(input, table) {
        let [v0, v1, fa, fb] = table.edges[e as usize];
        let hides = |q: [i32; 2], z: f32| {
            let t = buf.tri_id[at(q)];
            t != 0
                && t - 1 != fa
                && t - 1 != fb
                && buf.depth[at(q)] < z * (1.0 - EDGE_DEPTH_TOLERANCE)
        };
        let (p, q) = (input.verts[v0 as usize], input.verts[v1 as usize]);
        walk_edge(p, q, buf.width, buf.height, |pair, z| {
            if pair.iter().any(|&px| inside(px) && !hides(px, z)) {
                for px in pair.into_iter().filter(|&px| inside(px)) {
                    let m = &mut marks[at(px)];
                    m[0] = m[0].max(e + 1);
                    m[1] = m[1].max(!e);
                }
            }
        });
    }

    // Row by row in parallel over the active region (outside it all is plain background);
    // `nbrs(i, j)`: left, right, upper, lower neighbour (None outside the image).
    let region = input.active_region();
    let (cols, rows) = (
        region.x0 as usize..region.x1 as usize,
        region.y0 as usize..region.y1 as usize,
    );
    let (wu, hu) = (w as usize, h as usize);
    let nbrs = |i: usize, j: usize| {
        [
            (i > 0).then(|| j * wu + i - 1),
            (i + 1 < wu).then(|| j * wu + i + 1),
            (j > 0).then(|| (j - 1) * wu + i),
            (j + 1 < hu).then(|| (j + 1) * wu + i),
        ]
    };
    let tri = &buf.tri_id;
    buf.boundary
        .par_chunks_mut(wu)
        .enumerate()
        .filter(|(j, _)| rows.contains(j))
        .for_each(|(j, row)| {
            for i in cols.clone() {
                let p = j * wu + i;
                let bg = tri[p] == 0;
                let differs = nbrs(i, j)
                    .into_iter()
                    .any(|q| q.is_some_and(|q| (tri[q] == 0) != bg));
                row[i] = (marks[p][0] != 0 || differs) as u8;
            }
        });

    let shares_vertex = |a: u32, b: u32| {
        let (ea, eb) = (table.edges[a as usize], table.edges[b as usize]);
        ea[..2].iter().any(|v| eb[..2].contains(v))
    };
    let boundary = &buf.boundary;
    let bits = [BLOCKED_LEFT, BLOCKED_RIGHT, BLOCKED_UP, BLOCKED_DOWN];
    buf.class
        .par_chunks_mut(wu)
        .zip(buf.blocked.par_chunks_mut(wu))
        .enumerate()
        .for_each(|(j, (class_row, blocked_row))| {
            for (i, (class, blocked)) in class_row.iter_mut().zip(blocked_row).enumerate() {
                if !rows.contains(&j) || !cols.contains(&i) {
                    *blocked = border_blocked(i as u32, j as u32, buf.width, buf.height);
                    continue;
                }
                let p = j * wu + i;
                let [hi, lo] = marks[p];
                let on_boundary = boundary[p] != 0;
                *class = match (on_boundary, tri[p] != 0) {
                    (false, false) => PixelClass::Background,
                    (false, true) => PixelClass::Interior,
                    (true, _) if hi != 0 && hi - 1 != !lo && !shares_vertex(hi - 1, !lo) => {
                        PixelClass::ManyBoundary
                    }
                    (true, _) => PixelClass::InteriorBoundary,
                };
                *blocked = nbrs(i, j)
                    .into_iter()
                    .zip(bits)
                    .filter(|&(q, _)| q.is_none_or(|q| !on_boundary && boundary[q] != 0))
                    .fold(0u8, |acc, (_, bit)| acc | bit);
            }
        });
}

/// The GPU version of [`classify_cpu`]: compute pipelines of `shaders/boundary.wgsl`.
pub(crate) struct BoundaryPass {
    edges: wgpu::ComputePipeline,
    boundary: wgpu::ComputePipeline,
    classify: wgpu::ComputePipeline,
}

/// u32 words per pixel in the packed output `[tri | meta << OUTPUT_META_SHIFT, b0, b1]`, meta =
/// boundary | class << 1 | blocked << 3.
pub(crate) const OUTPUT_WORDS_PER_PIXEL: usize = 3;
/// Bit position of meta in the first output word (`META_SHIFT` in the shader); triangle ids must be
/// below `1 << OUTPUT_META_SHIFT`.
pub(crate) const OUTPUT_META_SHIFT: u32 = 25;

/// Buffers and bind groups the boundary passes use; `verts`, `faces`, `edges`, `silhouette` and
/// `raster` are written by the caller, `output` holds the packed per-pixel result (see the shader).
pub(crate) struct BoundaryResources {
    pub verts: wgpu::Buffer,
    pub faces: wgpu::Buffer,
    /// The raster pass's `[tri, b0, b1, depth]` texels of the region, copied here with rows
    /// [`raster_row_bytes`] apart.
    pub raster: wgpu::Buffer,
    pub edges: wgpu::Buffer,
    /// Indices into `edges` of this frame's silhouette edges ([`silhouette_edges`]).
    pub silhouette: wgpu::Buffer,
    pub output: wgpu::Buffer,
    params: wgpu::Buffer,
    marks: wgpu::Buffer,
    edges_bind_group: wgpu::BindGroup,
    boundary_bind_group: wgpu::BindGroup,
    classify_bind_group: wgpu::BindGroup,
    size: [u32; 2],
}

/// Bytes per texel of the raster pass's `Rgba32Uint` target.
pub(crate) const RASTER_TEXEL_BYTES: u32 = 16;

/// Bytes between rows of a `width`-texel raster copy (the copy alignment of wgpu).
pub(crate) fn raster_row_bytes(width: u32) -> u32 {
    (RASTER_TEXEL_BYTES * width).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
}

/// Workgroups along x of the edge dispatch (the y dimension takes the rest).
const EDGE_GROUPS_X: u32 = 65535;
const EDGE_GROUP_SIZE: u32 = 64;

impl BoundaryPass {
    pub fn new(device: &wgpu::Device) -> Self {
        let module =
            device.create_shader_module(wgpu::include_wgsl!("../../shaders/boundary.wgsl"));
        let pipeline = |entry| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        BoundaryPass {
            edges: pipeline("edges_main"),
            boundary: pipeline("boundary_main"),
            classify: pipeline("classify_main"),
        }
    }

    /// Allocates the raster copy, marks, flags, edge table (`edge_capacity` entries) and output for
    /// a `size` image, binding the caller's vertex and face buffers.
    pub fn resources(
        &self,
        device: &wgpu::Device,
        verts: wgpu::Buffer,
        faces: wgpu::Buffer,
        edge_capacity: usize,
        size: [u32; 2],
    ) -> BoundaryResources {
        let pixels = size[0] as u64 * size[1] as u64;
        let buffer = |label, bytes: u64, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let edges = buffer(
            "edges",
            16 * edge_capacity.max(1) as u64,
            U::STORAGE | U::COPY_DST,
        );
        let raster = buffer(
            "raster copy",
            raster_row_bytes(size[0]) as u64 * size[1] as u64,
            U::STORAGE | U::COPY_DST,
        );
        let silhouette = buffer(
            "silhouette edges",
            4 * edge_capacity.max(1) as u64,
            U::STORAGE | U::COPY_DST,
        );
        let marks = buffer("marks", 8 * pixels, U::STORAGE | U::COPY_DST);
        let flags = buffer("boundary flags", 4 * pixels, U::STORAGE);
        let output = buffer(
            "raster output",
            4 * OUTPUT_WORDS_PER_PIXEL as u64 * pixels,
            U::STORAGE | U::COPY_SRC,
        );
        let params = buffer("boundary params", 48, U::UNIFORM | U::COPY_DST);
        let bind = |pipeline: &wgpu::ComputePipeline, bindings: &[u32]| {
            let resource = |b| match b {
                0 => params.as_entire_binding(),
                1 => verts.as_entire_binding(),
                2 => silhouette.as_entire_binding(),
                3 => edges.as_entire_binding(),
                4 => raster.as_entire_binding(),
                6 => marks.as_entire_binding(),
                7 => output.as_entire_binding(),
                _ => flags.as_entire_binding(),
            };
            let entries: Vec<_> = bindings
                .iter()
                .map(|&binding| wgpu::BindGroupEntry {
                    binding,
                    resource: resource(binding),
                })
                .collect();
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &pipeline.get_bind_group_layout(0),
                entries: &entries,
            })
        };
        let edges_bind_group = bind(&self.edges, &[0, 1, 2, 3, 4, 6]);
        let boundary_bind_group = bind(&self.boundary, &[0, 3, 4, 6, 8]);
        let classify_bind_group = bind(&self.classify, &[0, 4, 7, 8]);
        BoundaryResources {
            verts,
            faces,
            raster,
            edges,
            silhouette,
            output,
            params,
            marks,
            edges_bind_group,
            boundary_bind_group,
            classify_bind_group,
            size,
        }
    }

    /// Records: clear marks, mark the visible parts of the `num_edges` uploaded silhouette edges,
    /// flag boundary pixels and their classes, add the blocked bits and pack every pixel of
    /// `region` (as passed to [`BoundaryResources::write_params`]).
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        res: &BoundaryResources,
        num_edges: u32,
        region: PixelRect,
    ) {
        encoder.clear_buffer(&res.marks, 0, None);
        let mut pass = encoder.begin_compute_pass(&Default::default());
        if num_edges > 0 {
            let groups = num_edges.div_ceil(EDGE_GROUP_SIZE);
            pass.set_pipeline(&self.edges);
            pass.set_bind_group(0, &res.edges_bind_group, &[]);
            pass.dispatch_workgroups(groups.min(EDGE_GROUPS_X), groups.div_ceil(EDGE_GROUPS_X), 1);
        }
        let groups = [region.width().div_ceil(8), region.height().div_ceil(8)];
        for (pipeline, bind_group) in [
            (&self.boundary, &res.boundary_bind_group),
            (&self.classify, &res.classify_bind_group),
        ] {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.dispatch_workgroups(groups[0], groups[1], 1);
        }
    }
}

impl BoundaryResources {
    /// Writes the uniform parameters for `num_edges` uploaded silhouette edges and the per-pixel
    /// `region`.
    pub fn write_params(&self, queue: &wgpu::Queue, num_edges: u32, region: PixelRect) {
        let [w, h] = self.size;
        let words = [
            w,
            h,
            num_edges,
            EDGE_GROUPS_X,
            EDGE_DEPTH_TOLERANCE.to_bits(),
            raster_row_bytes(region.width()) / RASTER_TEXEL_BYTES,
            region.x0,
            region.y0,
            region.width(),
            region.height(),
            0,
            0,
        ];
        queue.write_buffer(&self.params, 0, bytemuck::cast_slice(&words));
    }
}
