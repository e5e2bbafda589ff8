//! The built-in benchmark problems: both ways of writing the alignment agree.

use bodykit_autodiff::problems::AlignmentData;
use bodykit_autodiff::{dogleg, fd_jacobian, DoglegOptions, LeastSquares};

#[test]
fn alignment_scalar_and_array_forms_agree_and_match_finite_differences() {
    let data = AlignmentData::synthetic(7, 200);
    let x = [0.2, -0.1, 0.3, 0.05, 0.1, -0.2, 1.1];
    let array = data.problem().unwrap();
    let scalar = data.problem_scalar();
    let (ra, ja) = array.evaluate(&x, true).unwrap();
    let (rs, js) = scalar.evaluate(&x, true).unwrap();
    assert_eq!(ra.len(), rs.len());
    assert!(ra.iter().zip(&rs).all(|(a, b)| (a - b).abs() < 1e-12));
    let (ja, js) = (ja.unwrap().to_dense(), js.unwrap().to_dense());
    let fd = fd_jacobian(|x| scalar.evaluate(x, false).unwrap().0, &x, 1e-6);
    for ((a, s), f) in ja.iter().zip(&js).zip(&fd) {
        assert!((a - s).abs() < 1e-10, "array {a} vs scalar {s}");
        assert!((s - f).abs() < 1e-6, "scalar {s} vs finite differences {f}");
    }
}

#[test]
fn alignment_scalar_form_recovers_the_generating_transform() {
    let data = AlignmentData::synthetic(3, 500);
    let report = dogleg(
        &data.problem_scalar(),
        &AlignmentData::x0(),
        &DoglegOptions::default(),
    )
    .unwrap();
    for (x, t) in report.x.iter().zip(&data.truth) {
        assert!((x - t).abs() < 1e-3, "recovered {x}, truth {t}");
    }
}
