//! The drawing primitives of `Image`: rings and discs cover the pixels whose centre lies in
//! them, lines join their end pixels, text sets exactly its glyphs' pixels, pastes clip, and
//! `save_png` writes what `encode_png` encodes.

use bodykit_dr::image::Image;

const WHITE: [f64; 3] = [1.0; 3];
const INK: [f64; 3] = [0.2, 0.4, 0.6];

/// Pixels of `img` that are `color`.
fn pixels(img: &Image, color: [f64; 3]) -> Vec<(usize, usize)> {
    (0..img.height)
        .flat_map(|y| (0..img.width).map(move |x| (x, y)))
        .filter(|&(x, y)| img.pixel(x, y) == color)
        .collect()
}

#[test]
fn rings_cover_the_pixel_centres_between_their_radii() {
    let mut img = Image::rgb(40, 30, WHITE);
    let (centre, inner, outer) = ([17.3, 11.6], 2.5, 6.0);
    img.ring(centre, (inner, outer), INK, |_, _| true);
    let inked = pixels(&img, INK);
    for y in 0..img.height {
        for x in 0..img.width {
            let d = (x as f64 - centre[0]).hypot(y as f64 - centre[1]);
            let want = (inner..=outer).contains(&d);
            assert_eq!(inked.contains(&(x, y)), want, "pixel {x},{y} at {d:.2}");
        }
    }
    // The ring's pixels are about its area, centred on it.
    let area = std::f64::consts::PI * (outer * outer - inner * inner);
    assert!(
        (inked.len() as f64 - area).abs() < 0.1 * area,
        "{}",
        inked.len()
    );
    let n = inked.len() as f64;
    let mean = |f: fn(&(usize, usize)) -> usize| inked.iter().map(|p| f(p) as f64).sum::<f64>() / n;
    assert!((mean(|p| p.0) - centre[0]).abs() < 0.3);
    assert!((mean(|p| p.1) - centre[1]).abs() < 0.3);
    // `shown` masks pixels; a disc at the border is clipped, not a panic.
    let mut masked = Image::rgb(40, 30, WHITE);
    masked.ring(centre, (0.0, outer), INK, |x, _| x < 17);
    assert!(pixels(&masked, INK).iter().all(|p| p.0 < 17));
    masked.ring([0.0, 29.0], (0.0, 4.0), INK, |_, _| true);
    assert_eq!(masked.pixel(0, 29), INK);
}

#[test]
fn lines_join_their_end_pixels_without_gaps() {
    let mut img = Image::rgb(30, 20, WHITE);
    img.line([2.0, 3.0], [25.0, 14.0], INK);
    let inked = pixels(&img, INK);
    assert!(inked.contains(&(2, 3)) && inked.contains(&(25, 14)));
    // 8-connected: every column between the ends has a pixel, each within half a pixel of
    // the segment's height there.
    for x in 2..=25 {
        let y = 3.0 + (x as f64 - 2.0) * 11.0 / 23.0;
        let col: Vec<_> = inked.iter().filter(|p| p.0 == x).collect();
        assert!(!col.is_empty(), "gap at column {x}");
        assert!(
            col.iter().all(|p| (p.1 as f64 - y).abs() <= 1.0),
            "column {x}"
        );
    }
    // Off the image: clipped.
    img.line([-10.0, -10.0], [100.0, 5.0], INK);
}

#[test]
fn text_sets_exactly_its_glyphs_pixels() {
    let mut img = Image::rgb(120, 40, WHITE);
    let scale = 2;
    let end = img.text((3, 5), "Ab1", scale, INK, img.width);
    assert_eq!(end, 3 + 3 * 8 * scale);
    let set: usize = "Ab1"
        .bytes()
        .map(|c| {
            let rows = font8x8::legacy::BASIC_LEGACY[c as usize];
            rows.iter().map(|r| r.count_ones() as usize).sum::<usize>() * scale * scale
        })
        .sum();
    assert_eq!(pixels(&img, INK).len(), set);
    // Upright and unmirrored: the first glyph's rows top down, bit 0 leftmost.
    for (row, bits) in font8x8::legacy::BASIC_LEGACY[b'A' as usize]
        .iter()
        .enumerate()
    {
        for col in 0..8 {
            let on = img.pixel(3 + col * scale, 5 + row * scale) == INK;
            assert_eq!(on, bits & (1 << col) != 0, "'A' at {col},{row}");
        }
    }
    // Clipped at `right`.
    let mut clipped = Image::rgb(120, 40, WHITE);
    clipped.text((3, 5), "Ab1", scale, INK, 20);
    assert!(pixels(&clipped, INK).iter().all(|p| p.0 < 20));
}

#[test]
fn paste_copies_clipped_and_makes_grey_rgb() {
    let grey = Image::from_data(3, 2, 1, vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6]).unwrap();
    let mut img = Image::rgb(4, 3, WHITE);
    img.paste(&grey, 2, 2);
    assert_eq!(img.pixel(2, 2), [0.1; 3]);
    assert_eq!(img.pixel(3, 2), [0.2; 3]);
    assert_eq!(img.pixel(1, 2), WHITE);
    assert_eq!(img.pixel(2, 1), WHITE);
}

#[test]
fn save_png_writes_the_encoded_image() {
    let dir = std::env::temp_dir().join(format!("bodykit-dr-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut img = Image::rgb(5, 4, WHITE);
    img.put(1, 2, INK);
    let p = dir.join("img.png");
    img.save_png(&p).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), img.encode_png().unwrap());
    let back = image::open(&p).unwrap().into_rgb8();
    assert_eq!(back.get_pixel(1, 2).0, [51, 102, 153]);
    assert_eq!(back.get_pixel(0, 0).0, [255; 3]);
    // A missing folder is an error naming the file.
    let e = img.save_png(&dir.join("no/such/img.png")).unwrap_err();
    assert!(e.to_string().contains("img.png"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
