//! wgpu rasteriser: one render pass (`shaders/raster.wgsl`) writes triangle id, barycentrics and depth;
//! the boundary compute passes ([`boundary::BoundaryPass`]) mark occlusion boundaries, classify
//! pixels and pack everything into 12 bytes per pixel that are read back and unpacked in parallel
//! (depth and the third barycentric are recomputed on the CPU). Pipelines are built once; buffers and
//! textures are kept and reused while the image size and mesh capacity fit, and the edge table is
//! rebuilt only when the faces change.

use std::sync::{Arc, Mutex};

use wgpu::util::DeviceExt;

use rayon::prelude::*;

use super::boundary::{
    raster_row_bytes, silhouette_edges, BoundaryPass, BoundaryResources, EdgeTable,
    OUTPUT_META_SHIFT, OUTPUT_WORDS_PER_PIXEL,
};
use super::{border_blocked, PixelClass, PixelRect, RasterBuffers, RasterInput, Rasterizer, NEAR};
use crate::gpu::GpuContext;
use crate::DrError;

/// u32 words per pixel in the packed output.
const WORDS_PER_PIXEL: usize = OUTPUT_WORDS_PER_PIXEL;

/// Faces per draw call.
const DRAW_FACES: u32 = 1024;

/// Faces above this do not fit the packed triangle ids.
const MAX_FACES: u64 = (1 << OUTPUT_META_SHIFT) - 2;

/// `[tri, b0, b1, depth]` per pixel (see `shaders/raster.wgsl`).
const RASTER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Rasteriser on a wgpu device (see [`crate::raster`] for the conventions it shares with the CPU one).
pub struct GpuRasterizer {
    ctx: Arc<GpuContext>,
    pipeline: wgpu::RenderPipeline,
    boundary: BoundaryPass,
    frame: Mutex<Option<Frame>>,
}

impl GpuRasterizer {
    /// Opens a headless device ([`DrError::NoAdapter`] if there is none) and builds the pipelines.
    pub fn new() -> Result<Self, DrError> {
        Self::with_context(Arc::new(GpuContext::new()?))
    }

    /// Builds the pipelines on an existing device.
    pub fn with_context(ctx: Arc<GpuContext>) -> Result<Self, DrError> {
        let (pipeline, boundary) = ctx.checked("building the raster pipelines", || {
            let device = &ctx.device;
            let module =
                device.create_shader_module(wgpu::include_wgsl!("../../shaders/raster.wgsl"));
            let target = |format| {
                Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })
            };
            let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("raster"),
                layout: None,
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[target(RASTER_FORMAT)],
                }),
                multiview_mask: None,
                cache: None,
            });
            Ok((pipeline, BoundaryPass::new(device)))
        })?;
        Ok(GpuRasterizer {
            ctx,
            pipeline,
            boundary,
            frame: Mutex::new(None),
        })
    }

    /// The device this rasteriser runs on.
    pub fn context(&self) -> &Arc<GpuContext> {
        &self.ctx
    }

    /// Rejects inputs beyond the device limits before any GPU work.
    fn check_limits(&self, input: &RasterInput) -> Result<(), DrError> {
        let limits = self.ctx.device.limits();
        let max = limits.max_texture_dimension_2d;
        if input.width > max || input.height > max {
            return Err(DrError::ImageSize {
                width: input.width,
                height: input.height,
                max,
            });
        }
        let storage = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let pixels = input.width as u64 * input.height as u64;
        if input.faces.len() as u64 > MAX_FACES {
            return Err(DrError::TooLarge {
                what: "faces (packed triangle ids)",
                found: input.faces.len() as u64,
                limit: MAX_FACES,
            });
        }
        for (what, found) in [
            ("vertex buffer bytes", 12 * input.verts.len() as u64),
            ("face buffer bytes", 12 * input.faces.len() as u64),
            ("edge table bytes", 16 * 3 * input.faces.len() as u64),
            ("output buffer bytes", 4 * WORDS_PER_PIXEL as u64 * pixels),
        ] {
            if found > storage {
                return Err(DrError::TooLarge {
                    what,
                    found,
                    limit: storage,
                });
            }
        }
        Ok(())
    }
}

impl Rasterizer for GpuRasterizer {
    fn rasterize(&self, input: &RasterInput) -> Result<RasterBuffers, DrError> {
        input.validate()?;
        self.check_limits(input)?;
        let mut guard = self.frame.lock().unwrap_or_else(|e| e.into_inner());
        let fits = guard.as_ref().is_some_and(|f| f.fits(input));
        let region = input.active_region();
        if region.width() == 0 || region.height() == 0 {
            return Ok(unpack(&[], input, region));
        }
        let buffers = self.ctx.checked("rasterising", || {
            if !fits {
                *guard = Some(Frame::new(&self.ctx.device, self, input));
            }
            let frame = guard.as_mut().expect("frame was just created");
            frame.upload(&self.ctx, input);
            let silhouette = silhouette_edges(input, &frame.table);
            let num_edges = silhouette.len() as u32;
            if !silhouette.is_empty() {
                self.ctx.queue.write_buffer(
                    &frame.boundary.silhouette,
                    0,
                    bytemuck::cast_slice(&silhouette),
                );
            }
            frame
                .boundary
                .write_params(&self.ctx.queue, num_edges, region);
            let mut encoder = self.ctx.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("raster"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &frame.raster_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &frame.depth_view,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(0.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &frame.raster_bind_group, &[]);
                // Several draws: with one draw of all faces, lavapipe spent most of its time in
                // a loop over all of the draw's vertices that runs at every flush of its vertex
                // buffer (perf), i.e. quadratic in the draw's size.
                let corners = 3 * input.faces.len() as u32;
                for start in (0..corners).step_by(3 * DRAW_FACES as usize) {
                    pass.draw(start..corners.min(start + 3 * DRAW_FACES), 0..1);
                }
            }
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &frame.raster,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: region.x0,
                        y: region.y0,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &frame.boundary.raster,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(raster_row_bytes(region.width())),
                        rows_per_image: None,
                    },
                },
                wgpu::Extent3d {
                    width: region.width(),
                    height: region.height(),
                    depth_or_array_layers: 1,
                },
            );
            self.boundary
                .encode(&mut encoder, &frame.boundary, num_edges, region);
            let bytes =
                (4 * WORDS_PER_PIXEL) as u64 * region.width() as u64 * region.height() as u64;
            encoder.copy_buffer_to_buffer(&frame.boundary.output, 0, &frame.readback, 0, bytes);
            self.ctx.queue.submit([encoder.finish()]);
            read_back(&self.ctx, &frame.readback, bytes, |words| {
                unpack(words, input, region)
            })
        })?;
        Ok(buffers)
    }
}

/// Maps `buffer`, waits for the GPU and hands its first `bytes` as u32 words to `read` (no copy).
fn read_back<T>(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    bytes: u64,
    read: impl FnOnce(&[u32]) -> T,
) -> Result<T, DrError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, 0..bytes, move |r| drop(tx.send(r)));
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| DrError::Gpu(format!("waiting for the GPU: {e}")))?;
    rx.recv()
        .map_err(|e| DrError::Gpu(format!("mapping the readback buffer: {e}")))?
        .map_err(|e| DrError::Gpu(format!("mapping the readback buffer: {e}")))?;
    let out = {
        let view = buffer
            .get_mapped_range(0..bytes)
            .map_err(|e| DrError::Gpu(format!("reading the readback buffer: {e}")))?;
        read(bytemuck::cast_slice::<u8, u32>(&view))
    };
    buffer.unmap();
    Ok(out)
}

/// Splits the packed `[tri | meta << 25, b0, b1]` words of `region` (row-major in the region) into
/// [`RasterBuffers`], row by row in parallel: b2 = 1 − b0 − b1 and depth = Σ b_k z_k (the
/// perspective-correct barycentrics make this the depth at the pixel centre). Pixels outside the
/// region are background.
fn unpack(words: &[u32], input: &RasterInput, region: PixelRect) -> RasterBuffers {
    let (w, h) = (input.width, input.height);
    let mut buf = RasterBuffers::background(w, h);
    let meta_mask = (1u32 << OUTPUT_META_SHIFT) - 1;
    let region_row = WORDS_PER_PIXEL * region.width() as usize;
    let (x0, x1) = (region.x0 as usize, region.x1 as usize);
    buf.tri_id
        .par_chunks_mut(w as usize)
        .zip(buf.bary.par_chunks_mut(w as usize))
        .zip(buf.depth.par_chunks_mut(w as usize))
        .zip(buf.boundary.par_chunks_mut(w as usize))
        .zip(buf.class.par_chunks_mut(w as usize))
        .zip(buf.blocked.par_chunks_mut(w as usize))
        .enumerate()
        .for_each(
            |(j, (((((tri, bary), depth), boundary), class), blocked))| {
                let j = j as u32;
                let Some(row) = (region.y0..region.y1).contains(&j).then(|| {
                    let r = (j - region.y0) as usize;
                    &words[r * region_row..(r + 1) * region_row]
                }) else {
                    for (i, b) in blocked.iter_mut().enumerate() {
                        *b = border_blocked(i as u32, j, w, h);
                    }
                    return;
                };
                for i in (0..x0).chain(x1..w as usize) {
                    blocked[i] = border_blocked(i as u32, j, w, h);
                }
                for (i, px) in (x0..x1).zip(row.chunks_exact(WORDS_PER_PIXEL)) {
                    let (t, meta) = (px[0] & meta_mask, px[0] >> OUTPUT_META_SHIFT);
                    boundary[i] = (meta & 1) as u8;
                    class[i] = PixelClass::from_bits((meta >> 1) & 3);
                    blocked[i] = (meta >> 3) as u8 & 0xf;
                    if t == 0 {
                        continue;
                    }
                    let (b0, b1) = (f32::from_bits(px[1]), f32::from_bits(px[2]));
                    let b = [b0, b1, 1.0 - b0 - b1];
                    let z = input.faces[t as usize - 1].map(|v| input.verts[v as usize][2]);
                    tri[i] = t;
                    bary[i] = b;
                    depth[i] = b[0] * z[0] + b[1] * z[1] + b[2] * z[2];
                }
            },
        );
    buf
}

/// GPU resources for one image size and mesh capacity, reused across calls.
struct Frame {
    width: u32,
    height: u32,
    vert_capacity: usize,
    face_capacity: usize,
    raster: wgpu::Texture,
    raster_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    raster_bind_group: wgpu::BindGroup,
    boundary: BoundaryResources,
    readback: wgpu::Buffer,
    /// Faces whose edge table is uploaded, and that table.
    faces: Vec<[u32; 3]>,
    table: EdgeTable,
}

impl Frame {
    fn new(device: &wgpu::Device, raster: &GpuRasterizer, input: &RasterInput) -> Self {
        let (width, height) = (input.width, input.height);
        // Grow mesh capacity geometrically so slowly growing meshes do not reallocate every call.
        let vert_capacity = input.verts.len().next_power_of_two().max(16);
        let face_capacity = input.faces.len().next_power_of_two().max(16);
        let texture = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let raster_texture = texture(
            "raster",
            RASTER_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let raster_view = raster_texture.create_view(&Default::default());
        let depth_view = texture(
            "depth",
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .create_view(&Default::default());
        let storage = |label, bytes: usize| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let verts = storage("verts", 12 * vert_capacity);
        let faces = storage("faces", 12 * face_capacity);
        let params = [width as f32, height as f32, NEAR, 0.0];
        let raster_params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("raster params"),
            contents: bytemuck::cast_slice(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let entry = |binding, resource| wgpu::BindGroupEntry { binding, resource };
        let raster_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raster"),
            layout: &raster.pipeline.get_bind_group_layout(0),
            entries: &[
                entry(0, raster_params.as_entire_binding()),
                entry(1, verts.as_entire_binding()),
                entry(2, faces.as_entire_binding()),
            ],
        });
        let pixels = width as usize * height as usize;
        let boundary =
            raster
                .boundary
                .resources(device, verts, faces, 3 * face_capacity, [width, height]);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (4 * WORDS_PER_PIXEL * pixels) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Frame {
            width,
            height,
            vert_capacity,
            face_capacity,
            raster: raster_texture,
            raster_view,
            depth_view,
            raster_bind_group,
            boundary,
            readback,
            faces: Vec::new(),
            table: EdgeTable::new(&[]),
        }
    }

    fn fits(&self, input: &RasterInput) -> bool {
        (self.width, self.height) == (input.width, input.height)
            && input.verts.len() <= self.vert_capacity
            && input.faces.len() <= self.face_capacity
    }

    /// Writes the vertices and, when the faces changed, the faces and their edge table.
    fn upload(&mut self, ctx: &GpuContext, input: &RasterInput) {
        ctx.queue
            .write_buffer(&self.boundary.verts, 0, bytemuck::cast_slice(input.verts));
        if self.faces != input.faces {
            let table = EdgeTable::new(input.faces);
            ctx.queue
                .write_buffer(&self.boundary.faces, 0, bytemuck::cast_slice(input.faces));
            ctx.queue
                .write_buffer(&self.boundary.edges, 0, bytemuck::cast_slice(&table.edges));
            self.faces = input.faces.to_vec();
            self.table = table;
        }
    }
}
