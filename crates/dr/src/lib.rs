#![doc = include_str!("../README.md")]
//!
//! # Files
//!
//! - [`raster`]: projected triangles → per-pixel triangle id, barycentrics, depth
//!   ([`CpuRasterizer`] reference, [`GpuRasterizer`] on wgpu) and, in [`raster::boundary`],
//!   occlusion-boundary pixels and pixel classes (Sec 4.4.3);
//! - [`gpu`]: the headless wgpu device;
//! - [`camera`]: OpenCV projection `U(V, C)` and its Jacobians (Sec 4.4.2);
//! - [`normals`], [`light`]: per-vertex brightness `A` (spherical harmonics, point lights);
//! - [`render`]: colour / textured / depth / silhouette images `f(V, C, A)` and a [`Node`] of them;
//! - [`deriv`]: `∂f/∂U` by the thesis filters, chained to vertices, camera, `A`, texture;
//! - [`image`]: the one image type, its PNGs and drawing primitives for figures;
//! - [`image_ops`]: Gaussian pyramids, edge images, moments with derivatives;
//! - [`ortho`]: orthographic, Lambert-shaded views of triangles for previews.
//!
//! [`Node`]: bodykit_autodiff::Node

#![warn(missing_docs)]

pub mod camera;
pub mod deriv;
pub mod error;
pub mod gpu;
pub mod image;
pub mod image_ops;
pub mod light;
pub mod normals;
pub mod ortho;
pub mod raster;
pub mod render;

pub use self::image::Image;
pub use camera::Camera;
pub use error::DrError;
pub use gpu::GpuContext;
pub use image_ops::{gaussian_pyramid, Normalization};
pub use light::{Light, PointLight, SphericalHarmonics};
pub use raster::{
    CpuRasterizer, GpuRasterizer, PixelClass, RasterBuffers, RasterInput, Rasterizer,
};
