//! SVG to PNG in process (resvg), and pixel counts of the PNG read back: the plots' "not
//! blank, and the series are drawn" check, with no system rasterizer needed. Text is not
//! rendered (no fonts): the check is on the lines and marks.
#![allow(dead_code)]

use std::path::Path;

/// Pixel counts of an image.
#[derive(Debug, Clone, Copy)]
pub struct Ink {
    /// All pixels.
    pub pixels: usize,
    /// Pixels that are not (nearly) white.
    pub inked: usize,
    /// Pixels within 40 per channel of the colour asked for.
    pub near: usize,
}

/// Renders the SVG file `svg` to the PNG file `png` at its own size.
pub fn render_png(svg: &Path, png: &Path) {
    let text = std::fs::read_to_string(svg).unwrap();
    let tree = resvg::usvg::Tree::from_str(&text, &resvg::usvg::Options::default())
        .unwrap_or_else(|e| panic!("{} is not valid SVG: {e}", svg.display()));
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).expect("a non-empty size");
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap.save_png(png).unwrap();
    // to look at the figures: PLOT_PNG_DIR=/tmp/plots cargo test -p cli --test bake_plot
    if let Some(dir) = std::env::var_os("PLOT_PNG_DIR") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::copy(png, Path::new(&dir).join(png.file_name().unwrap())).unwrap();
    }
}

/// Reads the PNG file `png` back and counts its inked pixels and those near `rgb`.
pub fn ink(png: &Path, rgb: [u8; 3]) -> Ink {
    let pixmap = resvg::tiny_skia::Pixmap::load_png(png).unwrap();
    let mut ink = Ink {
        pixels: 0,
        inked: 0,
        near: 0,
    };
    for p in pixmap.pixels() {
        // the background is opaque white, so premultiplied = straight colour
        let c = p.demultiply();
        let px = [c.red(), c.green(), c.blue()];
        ink.pixels += 1;
        if c.alpha() > 0 && px.iter().any(|&v| v < 245) {
            ink.inked += 1;
        }
        if c.alpha() > 0 && (0..3).all(|k| (px[k] as i32 - rgb[k] as i32).abs() < 40) {
            ink.near += 1;
        }
    }
    ink
}
