//! Report figures: heat colours darken with the error in every channel (white at none,
//! saturated from `HEAT_MAX`), and the correctives figure shows each row's errors.

use bodykit_smpl::Model;
use bodykit_train::report::{correctives_figure, heat, HEAT_MAX};

/// Rec. 601 luma.
fn luma(c: [f64; 3]) -> f64 {
    0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]
}

#[test]
fn heat_colours_darken_monotonically_with_error() {
    assert_eq!(heat(0.0), [1.0; 3]);
    assert_eq!(heat(-1.0), heat(0.0));
    assert_eq!(heat(HEAT_MAX), heat(3.0 * HEAT_MAX));
    let mut last = heat(0.0);
    for k in 1..=300 {
        let e = k as f64 / 300.0 * HEAT_MAX;
        let c = heat(e);
        assert!(
            c.iter().zip(last).all(|(&a, b)| a <= b),
            "{e}: {c:?} after {last:?}"
        );
        assert!(
            luma(c) < luma(last),
            "{e}: luma {} after {}",
            luma(c),
            luma(last)
        );
        last = c;
    }
}

#[test]
fn the_correctives_figure_shows_each_rows_errors() {
    let model = Model::load("default").unwrap();
    // No error with plain LBS (top row), saturated with correctives (bottom row).
    let errors = vec![(0.0, 2.0 * HEAT_MAX); model.num_vertices()];
    let size = 96;
    let img = correctives_figure(&model, &errors, size).unwrap();
    assert_eq!((img.width, img.height), (2 * size, 2 * size));
    let drawn = |x: usize, y: usize| img.pixel(x, y) != [1.0; 3];
    let mut body = 0;
    for y in 0..size {
        for x in 0..2 * size {
            // The same silhouettes in both rows.
            assert_eq!(drawn(x, y), drawn(x, y + size), "pixel {x},{y}");
            if drawn(x, y) {
                body += 1;
                let [r, g, b] = img.pixel(x, y);
                assert!(r == g && g == b, "top row {x},{y}: {r} {g} {b} is not grey");
                let [r, g, b] = img.pixel(x, y + size);
                let hot = heat(HEAT_MAX);
                assert!(
                    r <= hot[0] && g <= hot[1] && b <= hot[2],
                    "bottom row {x},{y}"
                );
            }
        }
    }
    // Front and back each show a body.
    assert!(body > size * size / 10, "{body} body pixels");
}
