//! Stage's placement of a floorplan bitmap (Stage 4.1.1, `libstage/stage.cc`
//! `rotrects_from_image_file`, `blockgroup.cc` `CalcSize`, `block.cc`
//! `BlockPointToModelMeters`), so that a map drawn from a Stage world's image has its walls
//! exactly where Stage has them:
//!
//! 1. A pixel is an obstacle when its first sample (red, or grey) is at most 127; the other
//!    channels, alpha included, are ignored.
//! 2. Obstacle pixels become rectangles that Stage grows downwards while the pixel below is
//!    an obstacle and the row is not the image's last, so obstacle pixels in the last row
//!    yield rectangles of height zero: they are not obstacles.
//! 3. The bounding box of all rectangles (not the image) is stretched to the model's `size`
//!    and centred on the model's pose. So the world is `size` wide whatever margin the image
//!    has, and the metres per pixel are `size / box`.
//!
//! Stage then rasterises the rectangles' outlines into cells of the world's `resolution`
//! (1 cm in the seed world), which moves an edge by less than one such cell; we keep the
//! pixel edges.

use super::image::Raster;
use crate::sim::{Cell, Grid};

/// Stage's threshold: a pixel whose first sample exceeds it is free (`stage.cc`,
/// `const int threshold = 127`).
const FREE_ABOVE: u8 = 127;

/// Why a bitmap cannot be placed the way Stage places it.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum FloorplanError {
    /// The image has no obstacle pixel, so Stage's bounding box is empty.
    NoObstacles,
    /// The bounding box's aspect differs from the model size's, so Stage would stretch x
    /// and y differently: cells would not be square.
    Anisotropic {
        /// Bounding box, pixels (width, height).
        bounding_box: [usize; 2],
        /// Model size, metres.
        size: [f64; 2],
    },
}

impl std::fmt::Display for FloorplanError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FloorplanError::NoObstacles => write!(f, "the floorplan image has no obstacle pixel"),
            FloorplanError::Anisotropic { bounding_box: [w, h], size: [sx, sy] } => write!(
                f,
                "the obstacles' bounding box is {w} x {h} px but the model is {sx} x {sy} m: Stage would \
                 scale x and y differently"
            ),
        }
    }
}

impl std::error::Error for FloorplanError {}

/// The grid Stage's floorplan model of `size` metres centred on `centre` makes of `image`:
/// one cell per pixel of the obstacles' bounding box, row 0 at the bottom.
pub fn place(image: &Raster, size: [f64; 2], centre: [f64; 2]) -> Result<Grid, FloorplanError> {
    let obstacle = |x: usize, y: usize| {
        // Rule 2: the last row never holds an obstacle.
        y + 1 < image.height && image.samples[(y * image.width + x) * image.channels] <= FREE_ABOVE
    };
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for y in 0..image.height {
        for x in 0..image.width {
            if obstacle(x, y) {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
            }
        }
    }
    if x0 == usize::MAX {
        return Err(FloorplanError::NoObstacles);
    }
    let (width, height) = (x1 - x0, y1 - y0);
    let resolution = size[0] / width as f64;
    if (size[1] / height as f64 - resolution).abs() > 1e-9 * resolution {
        return Err(FloorplanError::Anisotropic { bounding_box: [width, height], size });
    }
    let cells = (0..height)
        .flat_map(|j| (0..width).map(move |i| (i, j)))
        .map(|(i, j)| if obstacle(x0 + i, y1 - 1 - j) { Cell::Occupied } else { Cell::Free })
        .collect();
    let origin = [centre[0] - size[0] / 2.0, centre[1] - size[1] / 2.0];
    Ok(Grid::new(width, height, resolution, origin, cells))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An RGBA image, white but for the listed dark pixels (x, y from the top-left).
    fn image(width: usize, height: usize, dark: &[(usize, usize)]) -> Raster {
        let mut samples = vec![255u8; width * height * 4];
        for &(x, y) in dark {
            // Dark red with full green and alpha: only the first sample counts.
            samples[(y * width + x) * 4] = 127;
        }
        Raster { width, height, channels: 4, samples }
    }

    #[test]
    fn the_obstacles_bounding_box_fills_the_model_size_and_rows_are_flipped() {
        // Obstacles at (2, 1) and (5, 4) in an 8 x 8 image: the box is x 2..6, y 1..5.
        let grid = place(&image(8, 8, &[(2, 1), (5, 4)]), [2.0, 2.0], [10.0, -4.0]).unwrap();
        assert_eq!((grid.width(), grid.height()), (4, 4));
        assert_eq!(grid.resolution(), 0.5);
        assert_eq!(grid.origin(), [9.0, -5.0]);
        // Image row 1 (near the top) is the grid's top row; image row 4 its bottom row.
        assert_eq!(grid.cell(0, 3), Some(Cell::Occupied));
        assert_eq!(grid.cell(3, 0), Some(Cell::Occupied));
        let occupied = grid.cells().iter().filter(|&&c| c == Cell::Occupied).count();
        assert_eq!(occupied, 2);
    }

    #[test]
    fn a_red_sample_above_127_is_free_and_the_last_row_holds_no_obstacle() {
        let mut raster = image(4, 4, &[(0, 0), (3, 2), (1, 3)]);
        raster.samples[(2 * 4 + 3) * 4] = 128;
        // Left: (0, 0) only, a one-pixel box.
        let grid = place(&raster, [1.0, 1.0], [0.0, 0.0]).unwrap();
        assert_eq!((grid.width(), grid.height()), (1, 1));
        let last_row_only = image(3, 3, &[(1, 2)]);
        assert_eq!(place(&last_row_only, [1.0, 1.0], [0.0, 0.0]), Err(FloorplanError::NoObstacles));
    }

    #[test]
    fn a_box_whose_aspect_differs_from_the_size_is_refused() {
        let err = place(&image(8, 8, &[(0, 0), (3, 1)]), [2.0, 2.0], [0.0, 0.0]).unwrap_err();
        assert_eq!(err, FloorplanError::Anisotropic { bounding_box: [4, 2], size: [2.0, 2.0] });
    }
}
