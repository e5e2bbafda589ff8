//! bodykit-mosh
