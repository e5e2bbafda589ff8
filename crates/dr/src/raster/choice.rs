//! A rasteriser picked by name (`auto`, `cpu`, `gpu`), as command lines and configs give it.

use std::str::FromStr;

use super::{best_available, CpuRasterizer, GpuRasterizer, Rasterizer};
use crate::DrError;

/// Which rasteriser to draw with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Choice {
    /// [`best_available`]: the GPU one on a hardware adapter, else the CPU one.
    #[default]
    Auto,
    /// [`CpuRasterizer`].
    Cpu,
    /// [`GpuRasterizer`], an error without a GPU adapter.
    Gpu,
}

impl Choice {
    /// The rasteriser this names.
    pub fn open(self) -> Result<Box<dyn Rasterizer + Send + Sync>, DrError> {
        Ok(match self {
            Choice::Auto => best_available().0,
            Choice::Cpu => Box::new(CpuRasterizer::default()),
            Choice::Gpu => Box::new(GpuRasterizer::new()?),
        })
    }
}

impl FromStr for Choice {
    type Err = DrError;

    /// `auto`, `cpu` or `gpu`.
    fn from_str(s: &str) -> Result<Choice, DrError> {
        match s {
            "auto" => Ok(Choice::Auto),
            "cpu" => Ok(Choice::Cpu),
            "gpu" => Ok(Choice::Gpu),
            _ => Err(DrError::invalid(
                "rasterizer",
                format!("{s:?} (expected auto, cpu or gpu)"),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::RasterInput;

    #[test]
    fn names_parse_and_cpu_opens_a_working_rasterizer() {
        let names = ["auto", "cpu", "gpu"].map(|n| n.parse::<Choice>().unwrap());
        assert_eq!(names, [Choice::Auto, Choice::Cpu, Choice::Gpu]);
        let err = "vulkan".parse::<Choice>().unwrap_err().to_string();
        assert!(
            err.contains("rasterizer") && err.contains("\"vulkan\""),
            "{err}"
        );
        // A triangle over the upper-left half of a 4×4 image covers pixel (1, 1), not (3, 3).
        let verts = [[0.0, 0.0, 1.0], [4.0, 0.0, 1.0], [0.0, 4.0, 1.0]].map(glam::Vec3::from_array);
        let input = RasterInput {
            verts: &verts,
            faces: &[[0, 1, 2]],
            width: 4,
            height: 4,
        };
        let buffers = Choice::Cpu.open().unwrap().rasterize(&input).unwrap();
        assert_eq!((buffers.tri_id[4 + 1], buffers.tri_id[15]), (1, 0));
    }
}
