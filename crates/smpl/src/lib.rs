//! bodykit-smpl: the SMPL body model (Loper 2017, ch. 5) — model data, file formats,
//! LBS/DQBS forward pass, analytic Jacobians, batched evaluation and body measurements.

pub mod batch;
pub mod blend;
pub mod builtin;
pub mod compact;
pub mod dqbs;
pub mod error;
pub mod export;
pub mod forward;
pub mod influences;
pub mod jacobian;
pub mod joints;
pub mod kinematics;
pub mod layout;
pub mod lbs;
mod load;
pub mod measure;
pub mod metrics;
pub mod model;
pub mod node;
pub mod npz;
pub mod params;
mod part;
pub mod pickle;
pub mod pickle_write;
pub mod points;
pub mod real;
pub mod rigid;

pub use batch::{BatchModel, BatchOutput};
pub use error::SmplError;
pub use forward::{Output, Skinning};
pub use jacobian::JacobianModel;
pub use load::ModelFormat;
pub use model::{Gender, Model};
pub use node::BodyNode;
pub use params::Params;
pub use real::Real;
