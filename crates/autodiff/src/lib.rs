//! bodykit-autodiff
