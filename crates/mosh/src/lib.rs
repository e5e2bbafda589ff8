//! bodykit-mosh: reading motion capture (C3D files, marker layouts) and MoSh.

pub mod c3d;
pub mod markers;
