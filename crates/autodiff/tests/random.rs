//! SplitMix64 gives the published reference stream, and the same one through `rand_core`.

use bodykit_autodiff::random::SplitMix64;
use rand_core::{RngCore, SeedableRng};

#[test]
fn stream_matches_the_reference_vector() {
    let mut rng = SplitMix64::new(1234567);
    let got = [rng.next_u64(), rng.next_u64(), rng.next_u64()];
    assert_eq!(
        got,
        [
            6457827717110365317,
            3203168211198807973,
            9817491932198370423
        ]
    );
}

#[test]
fn rand_core_draws_the_same_stream() {
    let mut own = SplitMix64::new(42);
    let mut core = SplitMix64::seed_from_u64(42);
    let mut bytes = SplitMix64::from_seed(42u64.to_le_bytes());
    for _ in 0..8 {
        let v = own.next_u64();
        assert_eq!(RngCore::next_u64(&mut core), v);
        let mut b = [0u8; 8];
        bytes.fill_bytes(&mut b);
        assert_eq!(u64::from_le_bytes(b), v);
    }
}

#[test]
fn uniform_and_gaussian_stay_in_range() {
    let mut rng = SplitMix64::new(7);
    let u: Vec<f64> = (0..10_000).map(|_| rng.uniform()).collect();
    assert!(u.iter().all(|&x| (0.0..1.0).contains(&x)));
    assert!((u.iter().sum::<f64>() / u.len() as f64 - 0.5).abs() < 0.01);
    assert!((0..1000).all(|_| (-2.0..3.0).contains(&rng.range(-2.0, 3.0))));
    let g: Vec<f64> = (0..10_000).map(|_| rng.gaussian()).collect();
    let mean = g.iter().sum::<f64>() / g.len() as f64;
    let var = g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / g.len() as f64;
    assert!(
        mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
        "{mean} {var}"
    );
}
