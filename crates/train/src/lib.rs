//! bodykit-train
