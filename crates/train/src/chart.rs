//! A line chart for report PNGs: held-out vertex error against the number of shape
//! components, one line per model on a log scale, tick labels in a 3×5 pixel font.

use crate::preview::Image;

/// Digits and '.' as 3×5 bitmaps, one row of 3 bits per entry (top row first).
const GLYPHS: [(char, [u8; 5]); 11] = [
    ('0', [7, 5, 5, 5, 7]),
    ('1', [2, 6, 2, 2, 7]),
    ('2', [7, 1, 7, 4, 7]),
    ('3', [7, 1, 7, 1, 7]),
    ('4', [5, 5, 7, 1, 1]),
    ('5', [7, 4, 7, 1, 7]),
    ('6', [7, 4, 7, 5, 7]),
    ('7', [7, 1, 1, 1, 1]),
    ('8', [7, 5, 7, 5, 7]),
    ('9', [7, 5, 7, 1, 7]),
    ('.', [0, 0, 0, 0, 2]),
];
/// Pixels per font dot.
const DOT: usize = 2;
const MARGIN: usize = 48;

/// `series` as (colour, y values at x = 0, 1, …) on log₁₀ y axes from `y_min` to `y_max`;
/// grid lines at the decades (labelled) and every 5 on x (labelled). Non-finite values leave
/// gaps.
pub fn log_lines(
    series: &[([u8; 3], Vec<f64>)],
    y_min: f64,
    y_max: f64,
    size: (usize, usize),
) -> Image {
    let (w, h) = size;
    let mut img = Image::new(w, h);
    let n = series.iter().map(|s| s.1.len()).max().unwrap_or(1).max(2);
    let (x0, x1, y0, y1) = (MARGIN, w - MARGIN / 2, h - MARGIN, MARGIN / 2);
    let px = |k: f64| x0 as f64 + k / (n - 1) as f64 * (x1 - x0) as f64;
    let py = |v: f64| {
        let t = (v.max(y_min).log10() - y_min.log10()) / (y_max.log10() - y_min.log10());
        y0 as f64 - t.clamp(0.0, 1.0) * (y0 - y1) as f64
    };
    let grey = [200, 200, 200];
    let mut decade = 10f64.powf(y_min.log10().ceil());
    while decade <= y_max * 1.0001 {
        let y = py(decade);
        line(&mut img, (x0 as f64, y), (x1 as f64, y), grey);
        text(&mut img, &format!("{decade}"), 4, y as usize - 5);
        decade *= 10.0;
    }
    for k in (0..n).step_by(5) {
        let x = px(k as f64);
        line(&mut img, (x, y0 as f64), (x, y1 as f64), grey);
        text(&mut img, &k.to_string(), x as usize - 3, y0 + 6);
    }
    line(
        &mut img,
        (x0 as f64, y0 as f64),
        (x1 as f64, y0 as f64),
        [0, 0, 0],
    );
    line(
        &mut img,
        (x0 as f64, y0 as f64),
        (x0 as f64, y1 as f64),
        [0, 0, 0],
    );
    for (colour, ys) in series {
        for (k, pair) in ys.windows(2).enumerate() {
            if !pair.iter().all(|v| v.is_finite()) {
                continue;
            }
            let a = (px(k as f64), py(pair[0]));
            let b = (px(k as f64 + 1.0), py(pair[1]));
            for d in [-1.0, 0.0, 1.0] {
                line(&mut img, (a.0, a.1 + d), (b.0, b.1 + d), *colour);
            }
        }
    }
    img
}

fn put(img: &mut Image, x: usize, y: usize, c: [u8; 3]) {
    if x < img.width && y < img.height {
        let i = 3 * (y * img.width + x);
        img.rgb[i..i + 3].copy_from_slice(&c);
    }
}

/// A straight segment, one pixel wide (sampled at half-pixel steps).
fn line(img: &mut Image, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
    let steps = (2.0 * (b.0 - a.0).abs().max((b.1 - a.1).abs()))
        .ceil()
        .max(1.0) as usize;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        if x >= 0.0 && y >= 0.0 {
            put(img, x.round() as usize, y.round() as usize, c);
        }
    }
}

/// Draws `s` (digits and '.') with its top-left corner at (x, y).
fn text(img: &mut Image, s: &str, x: usize, y: usize) {
    for (i, ch) in s.chars().enumerate() {
        let Some((_, rows)) = GLYPHS.iter().find(|g| g.0 == ch) else {
            continue;
        };
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    for (dx, dy) in (0..DOT).flat_map(|a| (0..DOT).map(move |b| (a, b))) {
                        let gx = x + i * 4 * DOT + col * DOT + dx;
                        put(img, gx, y + r * DOT + dy, [0, 0, 0]);
                    }
                }
            }
        }
    }
}
