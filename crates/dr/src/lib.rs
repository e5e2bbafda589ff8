//! bodykit-dr
