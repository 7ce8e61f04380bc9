//! Drawing a map, and episodes on it, as a PNG, in the style of the paper's trajectory figures:
//! free space white, obstacles black, unknown grey; each episode's path as a line, its start a
//! green dot, its target red, where it ended yellow, and its crashes magenta crosses.

use super::episodes::EpisodeTrace;
use crate::sim::{Cell, Grid};

/// Colour of free cells.
pub const FREE: [u8; 3] = [255, 255, 255];
/// Colour of occupied cells.
pub const OCCUPIED: [u8; 3] = [0, 0, 0];
/// Colour of unknown cells.
pub const UNKNOWN: [u8; 3] = [150, 150, 150];
/// Colour of paths.
pub const PATH: [u8; 3] = [30, 90, 220];
/// Colour of start markers.
pub const START: [u8; 3] = [0, 180, 0];
/// Colour of target markers.
pub const TARGET: [u8; 3] = [230, 0, 0];
/// Colour of end markers.
pub const END: [u8; 3] = [255, 215, 0];
/// Colour of crash crosses.
pub const CRASH: [u8; 3] = [255, 0, 255];
/// Marker outlines.
const OUTLINE: [u8; 3] = [40, 40, 40];

/// Radius of the start, target and end dots, pixels.
pub const DOT_RADIUS: f64 = 6.0;
/// Half the length of a crash cross's arms, pixels.
pub const CROSS_ARM: f64 = 8.0;
/// Half the width of paths and crosses, pixels.
const LINE_HALF_WIDTH: f64 = 1.0;
/// The long side of a default rendering is at least this many pixels.
const READABLE_SIDE: usize = 800;

/// An RGB image, rows top first.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height` pixels.
    pub pixels: Vec<[u8; 3]>,
}

impl Image {
    /// The pixel in column `x`, row `y` (row 0 at the top).
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        self.pixels[y * self.width + x]
    }

    /// The image as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(self.pixels.as_flattened())?;
        writer.finish()?;
        Ok(out)
    }

    /// Paints the pixels whose centres lie within `half_width` of the segment `a`-`b`
    /// (pixel coordinates, y down); a point when `a == b`.
    fn segment(&mut self, a: [f64; 2], b: [f64; 2], half_width: f64, colour: [u8; 3]) {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length2 = dx * dx + dy * dy;
        let x_range = a[0].min(b[0]) - half_width..=a[0].max(b[0]) + half_width;
        let y_range = a[1].min(b[1]) - half_width..=a[1].max(b[1]) + half_width;
        let clip = |v: f64, n: usize| v.floor().clamp(0.0, n as f64) as usize;
        for y in clip(*y_range.start(), self.height)..clip(*y_range.end() + 1.0, self.height) {
            for x in clip(*x_range.start(), self.width)..clip(*x_range.end() + 1.0, self.width) {
                let (px, py) = (x as f64 + 0.5 - a[0], y as f64 + 0.5 - a[1]);
                let t = if length2 > 0.0 { ((px * dx + py * dy) / length2).clamp(0.0, 1.0) } else { 0.0 };
                if (px - t * dx).hypot(py - t * dy) <= half_width {
                    self.pixels[y * self.width + x] = colour;
                }
            }
        }
    }

    fn dot(&mut self, centre: [f64; 2], colour: [u8; 3]) {
        self.segment(centre, centre, DOT_RADIUS + 1.0, OUTLINE);
        self.segment(centre, centre, DOT_RADIUS, colour);
    }

    fn cross(&mut self, c: [f64; 2]) {
        let a = CROSS_ARM;
        self.segment([c[0] - a, c[1] - a], [c[0] + a, c[1] + a], LINE_HALF_WIDTH, CRASH);
        self.segment([c[0] - a, c[1] + a], [c[0] + a, c[1] - a], LINE_HALF_WIDTH, CRASH);
    }
}

/// Pixels per cell for a readable picture: the long side gets at least 800 pixels.
pub fn default_scale(grid: &Grid) -> usize {
    READABLE_SIDE.div_ceil(grid.width().max(grid.height()).max(1)).max(1)
}

/// Draws `grid` with `scale` x `scale` pixels per cell, and `traces` on it.
pub fn render(grid: &Grid, traces: &[EpisodeTrace], scale: usize) -> Image {
    let (width, height) = (grid.width() * scale, grid.height() * scale);
    let mut pixels = Vec::with_capacity(width * height);
    for y in 0..height {
        let j = grid.height() - 1 - y / scale;
        pixels.extend((0..width).map(|x| match grid.cell(x / scale, j) {
            Some(Cell::Free) => FREE,
            Some(Cell::Occupied) => OCCUPIED,
            _ => UNKNOWN,
        }));
    }
    let mut image = Image { width, height, pixels };
    // Map-frame metres to pixel coordinates (x right, y down).
    let pixels_per_metre = scale as f64 / grid.resolution();
    let [x0, _, _, y1] = grid.bounds();
    let to_pixel = |p: [f64; 2]| [(p[0] - x0) * pixels_per_metre, (y1 - p[1]) * pixels_per_metre];
    for trace in traces {
        for pair in trace.path.windows(2) {
            image.segment(to_pixel(pair[0]), to_pixel(pair[1]), LINE_HALF_WIDTH, PATH);
        }
    }
    for trace in traces {
        image.dot(to_pixel([trace.start[0], trace.start[1]]), START);
        // The end before the target: a successful episode ends on its target, which stays red.
        image.dot(to_pixel(trace.end()), END);
        image.dot(to_pixel(trace.target), TARGET);
    }
    // Crosses last: a crashed episode often ends where it crashed.
    for trace in traces {
        trace.crashes.iter().for_each(|&c| image.cross(to_pixel(c)));
    }
    image
}
