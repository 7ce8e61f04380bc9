//! The occupancy grid every part of the simulator works on.
//!
//! Cell (i, j) is column i (x grows with i) and row j (y grows with j, row 0 at the bottom),
//! so the map_server convention "origin = pose of the lower-left pixel" maps directly: the
//! lower-left corner of cell (0, 0) is at `origin`. Unknown cells are obstacles in the
//! simulator (a robot must never plan or drive through what nobody has seen).

/// What a cell holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cell {
    /// Known to be free.
    Free,
    /// Known to be occupied.
    Occupied,
    /// Unknown (map_server's "neither free nor occupied").
    Unknown,
}

/// A 2D occupancy grid in the map frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 2],
    /// `blocked[j * width + i]`: occupied or unknown.
    blocked: Vec<bool>,
    cells: Vec<Cell>,
}

impl Grid {
    /// A grid from cells in row-major order, row 0 at the bottom. `cells.len()` must be
    /// `width * height`, `resolution` positive.
    pub fn new(width: usize, height: usize, resolution: f64, origin: [f64; 2], cells: Vec<Cell>) -> Self {
        assert_eq!(cells.len(), width * height, "grid cells");
        assert!(resolution > 0.0 && resolution.is_finite(), "grid resolution");
        let blocked = cells.iter().map(|&c| c != Cell::Free).collect();
        Grid { width, height, resolution, origin, blocked, cells }
    }

    /// An all-free grid.
    pub fn free(width: usize, height: usize, resolution: f64, origin: [f64; 2]) -> Self {
        Self::new(width, height, resolution, origin, vec![Cell::Free; width * height])
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Cell side, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Map-frame position of the lower-left corner of cell (0, 0).
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }

    /// Map-frame extent: (min x, min y, max x, max y).
    pub fn bounds(&self) -> [f64; 4] {
        let [x0, y0] = self.origin;
        [x0, y0, x0 + self.width as f64 * self.resolution, y0 + self.height as f64 * self.resolution]
    }

    /// The cell at (i, j), or `None` outside the grid.
    pub fn cell(&self, i: usize, j: usize) -> Option<Cell> {
        (i < self.width && j < self.height).then(|| self.cells[j * self.width + i])
    }

    /// Sets a cell (ignored outside the grid).
    pub fn set(&mut self, i: usize, j: usize, cell: Cell) {
        if i < self.width && j < self.height {
            self.cells[j * self.width + i] = cell;
            self.blocked[j * self.width + i] = cell != Cell::Free;
        }
    }

    /// Whether (i, j) is an obstacle for the simulator: occupied, unknown, or outside the grid.
    #[inline]
    pub fn is_blocked(&self, i: i64, j: i64) -> bool {
        if i < 0 || j < 0 || i >= self.width as i64 || j >= self.height as i64 {
            return true;
        }
        self.blocked[j as usize * self.width + i as usize]
    }

    /// Row-major cells (row 0 at the bottom).
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Row-major blocked flags (row 0 at the bottom).
    pub fn blocked_cells(&self) -> &[bool] {
        &self.blocked
    }

    /// The cell containing map-frame point (x, y), possibly outside the grid.
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> (i64, i64) {
        (
            ((x - self.origin[0]) / self.resolution).floor() as i64,
            ((y - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    /// Map-frame centre of cell (i, j).
    pub fn centre_of(&self, i: i64, j: i64) -> [f64; 2] {
        [
            self.origin[0] + (i as f64 + 0.5) * self.resolution,
            self.origin[1] + (j as f64 + 0.5) * self.resolution,
        ]
    }
}
