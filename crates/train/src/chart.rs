//! A line chart for report PNGs: held-out vertex error against the number of shape
//! components, one line per model on a log scale, with labelled ticks.

use bodykit_dr::image::Image;

/// Free pixels left of and below the plot (half of it above and to the right).
const MARGIN: usize = 48;
const BLACK: [f64; 3] = [0.0; 3];
const GRID: [f64; 3] = [0.78; 3];
/// Width of one 8×8 glyph of the tick labels.
const GLYPH: usize = 8;

/// `series` as (colour, y values at x = 0, 1, …) on log₁₀ y axes from `y_min` to `y_max`;
/// grid lines at the decades (labelled) and every 5 on x (labelled). Non-finite values leave
/// gaps.
pub fn log_lines(
    series: &[([f64; 3], Vec<f64>)],
    y_min: f64,
    y_max: f64,
    size: (usize, usize),
) -> Image {
    let (w, h) = size;
    let mut img = Image::rgb(w, h, [1.0; 3]);
    let n = series.iter().map(|s| s.1.len()).max().unwrap_or(1).max(2);
    let (x0, x1, y0, y1) = (MARGIN, w - MARGIN / 2, h - MARGIN, MARGIN / 2);
    let px = |k: f64| x0 as f64 + k / (n - 1) as f64 * (x1 - x0) as f64;
    let py = |v: f64| {
        let t = (v.max(y_min).log10() - y_min.log10()) / (y_max.log10() - y_min.log10());
        y0 as f64 - t.clamp(0.0, 1.0) * (y0 - y1) as f64
    };
    let mut decade = 10f64.powf(y_min.log10().ceil());
    while decade <= y_max * 1.0001 {
        let y = py(decade);
        img.line([x0 as f64, y], [x1 as f64, y], GRID);
        let at = (4, (y as usize).saturating_sub(GLYPH / 2));
        img.text(at, &format!("{decade}"), 1, BLACK, x0);
        decade *= 10.0;
    }
    for k in (0..n).step_by(5) {
        let x = px(k as f64);
        img.line([x, y0 as f64], [x, y1 as f64], GRID);
        let label = k.to_string();
        let at = ((x as usize).saturating_sub(label.len() * GLYPH / 2), y0 + 6);
        img.text(at, &label, 1, BLACK, w);
    }
    img.line([x0 as f64, y0 as f64], [x1 as f64, y0 as f64], BLACK);
    img.line([x0 as f64, y0 as f64], [x0 as f64, y1 as f64], BLACK);
    for (colour, ys) in series {
        for (k, pair) in ys.windows(2).enumerate() {
            if !pair.iter().all(|v| v.is_finite()) {
                continue;
            }
            let a = [px(k as f64), py(pair[0])];
            let b = [px(k as f64 + 1.0), py(pair[1])];
            for d in [-1.0, 0.0, 1.0] {
                img.line([a[0], a[1] + d], [b[0], b[1] + d], *colour);
            }
        }
    }
    img
}
