//! Pose-parameter training of SMPL (thesis Sec 5.4.1, 5.4.3, Sparse SMPL Sec 5.5.2).

pub mod initial;
pub mod mirror;
pub mod pose_fit;
pub mod posing;
pub mod subject;
