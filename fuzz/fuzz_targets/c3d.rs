//! Any bytes given to the C3D reader give a file or an error, never a panic or a huge
//! allocation (run with `-malloc_limit_mb=64`). A successful read is internally consistent.
#![no_main]

use bodykit_c3d::C3d;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(c3d) = C3d::from_bytes(data) {
        let p = &c3d.points;
        assert_eq!(p.positions.len(), p.n_frames * p.n_points());
        assert!(p.n_frames <= p.declared_frames);
        assert_eq!(p.kinds.len(), p.n_points());
        assert_eq!(p.descriptions.len(), p.n_points());
        let _ = p.invalid_fraction_per_point();
        let _ = p.last_frame();
    }
});
