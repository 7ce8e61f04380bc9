//! From pixels to occupancy, exactly as ROS 1 map_server does it (`map_server/src/image_loader.cpp`,
//! `loadMapFromFile`, and the "Value Interpretation" section of its documentation):
//!
//! 1. average the pixel's channels to a grey level `v` in 0..=255. In trinary mode alpha is one
//!    of the averaged channels (map_server keeps that "to preserve existing behaviour"); in
//!    scale and raw modes only the colour channels are averaged;
//! 2. with `negate`, `v = 255 - v`;
//! 3. raw mode stores `v` itself (truncated to a byte);
//! 4. otherwise the occupancy probability is `p = (255 - v) / 255`: `p > occupied_thresh`
//!    gives 100 (occupied), `p < free_thresh` gives 0 (free); in between, trinary mode gives -1
//!    (unknown), and scale mode gives `99 * (p - free_thresh) / (occupied_thresh - free_thresh)`
//!    truncated, or -1 for a fully transparent pixel.
//!
//! One deliberate difference: for an RGB image without alpha, map_server reads the blue channel
//! as "alpha", so in scale mode a blue-free pixel turns unknown. We treat such images as opaque.

use super::image::Raster;
use crate::sim::Cell;

/// map_server's `mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Free, occupied or unknown (the default).
    Trinary,
    /// Like trinary, but values between the thresholds are graded 0..=98.
    Scale,
    /// The grey level is the value.
    Raw,
}

/// The YAML fields that say how pixels become occupancy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interpretation {
    /// map_server's `mode`.
    pub mode: Mode,
    /// `negate: 1`: dark pixels are free.
    pub negate: bool,
    /// Above this probability, a cell is occupied.
    pub occupied_thresh: f64,
    /// Below this probability, a cell is free.
    pub free_thresh: f64,
}

/// The `nav_msgs/OccupancyGrid` values of an image: row 0 at the bottom (map_server flips the
/// image's rows so that cell (0, 0) is the lower-left pixel), 0 = free, 100 = occupied,
/// -1 = unknown, other values graded (scale) or raw.
pub fn occupancy(raster: &Raster, how: &Interpretation) -> Vec<i8> {
    let channels = raster.channels;
    let has_alpha = channels == 4;
    let averaged = if has_alpha && how.mode != Mode::Trinary { channels - 1 } else { channels };
    let mut values = Vec::with_capacity(raster.width * raster.height);
    for row in raster.samples.chunks_exact(raster.width * channels).rev() {
        values.extend(row.chunks_exact(channels).map(|pixel| {
            let sum: u32 = pixel[..averaged].iter().map(|&s| u32::from(s)).sum();
            let mut grey = f64::from(sum) / averaged as f64;
            if how.negate {
                grey = 255.0 - grey;
            }
            let transparent = has_alpha && pixel[channels - 1] == 0;
            value(grey, transparent, how)
        }));
    }
    values
}

fn value(grey: f64, transparent: bool, how: &Interpretation) -> i8 {
    if how.mode == Mode::Raw {
        // map_server assigns the double to an unsigned char (truncation) and stores that byte
        // in the int8 array, so 255 reads back as -1 (unknown).
        return grey as u8 as i8;
    }
    let p = (255.0 - grey) / 255.0;
    if p > how.occupied_thresh {
        100
    } else if p < how.free_thresh {
        0
    } else if how.mode == Mode::Trinary || transparent {
        -1
    } else {
        (99.0 * (p - how.free_thresh) / (how.occupied_thresh - how.free_thresh)) as i8
    }
}

/// The simulator's cell for an occupancy value. Only the two certain values are free or
/// occupied; graded values lie between the thresholds, which trinary mode calls unknown, and so
/// do we (the simulator treats unknown as an obstacle). Raw values outside 0..=100 are not
/// occupancy values at all and are unknown too (as in ROS 2's nav2 map_io).
pub fn cell(value: i8) -> Cell {
    match value {
        0 => Cell::Free,
        100 => Cell::Occupied,
        _ => Cell::Unknown,
    }
}

/// The occupancy value of a cell (the inverse of [`cell`] on its certain values).
pub fn value_of(cell: Cell) -> i8 {
    match cell {
        Cell::Free => 0,
        Cell::Occupied => 100,
        Cell::Unknown => -1,
    }
}
