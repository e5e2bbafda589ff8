//! Cross-crate integration tests live in `tests/tests/`; this library holds what they share with
//! the fuzz targets in `fuzz/`.

pub mod readers;
