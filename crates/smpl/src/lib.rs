//! bodykit-smpl
