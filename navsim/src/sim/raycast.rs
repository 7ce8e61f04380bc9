//! Ray casting on the occupancy grid: distance-field-accelerated exact grid traversal.
//!
//! Method ("sphere tracing" on the grid, finished by exact cell traversal):
//! - From a point in cell c, every blocked cell is at least `D(c) - sqrt(2)·res` away, where
//!   D(c) is the distance between cell centres from [`DistanceField`] (the point may sit in a
//!   corner of c, and the nearest point of the blocked cell may sit in a corner of it). The ray
//!   can jump that far without entering a blocked cell.
//! - When the safe jump is shorter than one cell, the ray advances to the exit of its current
//!   cell instead (Amanatides & Woo 1987), testing each cell it enters.
//!
//! The range returned is therefore the distance at which the ray enters the first blocked cell
//! (to ~1e-9 m), and no beam ever passes through a blocked cell. A scan advances four rays in
//! the same loop ([`RayCaster::cast_lanes`]) so that their dependent loads overlap. In open space the cost grows
//! with the logarithm of the free distance rather than linearly, as in range_libc's ray
//! marching, but without its approximation. The other methods, and why this one was chosen
//! over them, are in docs/simulator.md: plain Bresenham/DDA costs one step per cell (200 steps for a
//! 10 m beam at 0.05 m), and range_libc's CDDT or giant lookup tables need memory per map and
//! angle and lose exactness.

use super::distance::DistanceField;
use super::grid::Grid;
use policy_core::obs::{HOKUYO_ERROR_CODE_LIMIT_M, PoolingPlan};
use policy_core::robot::laser;
use std::ops::Range;

/// Extra distance added after reaching a cell boundary, so that the next lookup falls in the
/// next cell (in cell units).
const BOUNDARY_NUDGE: f64 = 1e-9;
/// Safe jumps shorter than this (in cells) are replaced by a step to the cell's exit: close to
/// a wall the jumps shrink geometrically, and one exact step is cheaper than several tiny ones.
const MIN_JUMP: f64 = 0.25;
/// Rays cast together by [`LaserSpec::scan`].
const LANES: usize = 4;
/// Marks a blocked cell in the jump table (free cells have jumps >= 1 - sqrt 2 > -1).
const BLOCKED: f32 = -10.0;

/// A grid prepared for ray casting.
#[derive(Clone, Debug)]
pub struct RayCaster {
    grid: Grid,
    field: DistanceField,
    /// `D(c) - sqrt(2)·res`, the safe jump from anywhere in cell c, in cells, on the grid
    /// padded by one cell on every side; [`BLOCKED`] marks blocked cells and the padding, so
    /// the loop needs one load per cell and no bounds test (a ray cannot leave the padding).
    jump: Vec<f32>,
    /// Padded width.
    stride: usize,
}

impl RayCaster {
    /// Prepares `grid` (computes its distance field).
    pub fn new(grid: Grid) -> Self {
        let field = DistanceField::new(&grid);
        let (w, h, res) = (grid.width(), grid.height(), grid.resolution());
        let stride = w + 2;
        let mut jump = vec![BLOCKED; stride * (h + 2)];
        for j in 0..h {
            for i in 0..w {
                if !grid.is_blocked(i as i64, j as i64) {
                    let d = f64::from(field.at(i as i64, j as i64)) / res;
                    jump[(j + 1) * stride + i + 1] = (d - std::f64::consts::SQRT_2) as f32;
                }
            }
        }
        RayCaster { grid, field, jump, stride }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The distance field of the grid.
    pub fn field(&self) -> &DistanceField {
        &self.field
    }

    /// Distance from `origin` (map frame, metres) along heading `angle` (radians) to the first
    /// blocked cell, or `max_range` if there is none within it. A ray starting inside a blocked
    /// cell returns 0.
    #[inline]
    pub fn cast(&self, origin: [f64; 2], angle: f64, max_range: f64) -> f64 {
        let (dy, dx) = angle.sin_cos();
        self.cast_along(origin, [dx, dy], max_range)
    }

    /// [`RayCaster::cast`] along the unit vector `direction`.
    #[inline]
    pub fn cast_along(&self, origin: [f64; 2], direction: [f64; 2], max_range: f64) -> f64 {
        let [range] = self.cast_lanes(origin, [direction], max_range);
        range
    }

    /// Casts `N` rays from one origin together. Each ray is a chain of dependent steps (a
    /// position gives a table load gives the next position), so one ray at a time leaves the
    /// processor waiting on latency; advancing several independent rays in the same loop lets
    /// their steps overlap. Results are identical to casting each ray alone.
    #[inline]
    pub fn cast_lanes<const N: usize>(
        &self,
        origin: [f64; 2],
        directions: [[f64; 2]; N],
        max_range: f64,
    ) -> [f64; N] {
        self.trace(origin, directions, max_range, None).0
    }

    /// The rays of [`RayCaster::cast_lanes`], and the reach they end with. With
    /// `nearest_floor`, each return also lowers the reach of the rays still in flight to that
    /// return (but not below the floor), so that a ray that cannot return nearer than the
    /// nearest so far stops, reading the reach it was stopped at: what a minimum over the rays
    /// needs. A ray's path does not depend on its reach, so every ray that returns within the
    /// reach reads exactly what it reads alone. Without, the reach stays `max_range`.
    #[inline]
    fn trace<const N: usize>(
        &self,
        origin: [f64; 2],
        directions: [[f64; 2]; N],
        max_range: f64,
        nearest_floor: Option<f64>,
    ) -> ([f64; N], f64) {
        let res = self.grid.resolution();
        let [ox, oy] = self.grid.origin();
        // Padded cell units: the grid's cell (i, j) spans [i + 1, i + 2) x [j + 1, j + 2).
        let (x0, y0) = ((origin[0] - ox) / res + 1.0, (origin[1] - oy) / res + 1.0);
        let (pw, ph) = (self.stride as f64, (self.jump.len() / self.stride) as f64);
        if !(x0 >= 0.0 && y0 >= 0.0 && x0 < pw && y0 < ph) {
            return ([0.0; N], max_range); // outside the grid, which is blocked
        }
        let mut reach = max_range;
        let mut limit = reach / res;
        let mut lanes = directions.map(|[dx, dy]| Lane::new(x0, y0, dx, dy));
        let mut out = [max_range; N];
        let mut active = N;
        while active > 0 {
            for (lane, out) in lanes.iter_mut().zip(out.iter_mut()) {
                if lane.done {
                    continue;
                }
                if let Some(t) = lane.advance(&self.jump, self.stride, limit) {
                    *out = (t * res).min(reach);
                    lane.done = true;
                    active -= 1;
                    if let Some(floor) = nearest_floor {
                        reach = reach.min(*out).max(floor);
                        limit = reach / res;
                    }
                }
            }
        }
        (out, reach)
    }
}

/// One ray in flight, in padded cell units.
#[derive(Clone, Copy)]
struct Lane {
    x: f64,
    y: f64,
    dx: f64,
    dy: f64,
    /// Travel per unit of distance to the next x / y boundary.
    inv_dx: f64,
    inv_dy: f64,
    t: f64,
    done: bool,
}

impl Lane {
    fn new(x: f64, y: f64, dx: f64, dy: f64) -> Self {
        let inv = |d: f64| if d != 0.0 { 1.0 / d } else { f64::INFINITY };
        Lane { x, y, dx, dy, inv_dx: inv(dx), inv_dy: inv(dy), t: 0.0, done: false }
    }

    /// One step; `Some(distance)` when the ray entered a blocked cell or passed `limit`.
    #[inline(always)]
    fn advance(&mut self, jump_table: &[f32], stride: usize, limit: f64) -> Option<f64> {
        // `as usize` truncates, which is floor for these non-negative coordinates
        // (f64::floor would be a libm call on baseline x86-64, the hot spot of this loop).
        let (i, j) = (self.x as usize, self.y as usize);
        let jump = f64::from(jump_table[j * stride + i]);
        if jump < -1.0 {
            return Some(self.t);
        }
        if jump >= MIN_JUMP {
            return self.step(jump, limit);
        }
        // Exit of the current cell along the ray.
        let (fi, fj) = (i as f64, j as f64);
        let tx = if self.dx > 0.0 { (fi + 1.0 - self.x) * self.inv_dx } else { (fi - self.x) * self.inv_dx };
        let ty = if self.dy > 0.0 { (fj + 1.0 - self.y) * self.inv_dy } else { (fj - self.y) * self.inv_dy };
        // 0 x inf is NaN: a ray with no x (y) motion, lying on an x (y) boundary, never
        // crosses it.
        let distance = |t: f64| if t.is_nan() { f64::INFINITY } else { t.abs() };
        let (ax, ay) = (distance(tx), distance(ty));
        let crosses_x = ax <= ay;
        let done = self.step(ax.min(ay) + BOUNDARY_NUDGE, limit);
        // Make sure the ray has left its cell. Along a direction within about 1e-4 rad of an
        // axis, the nudge's move across the boundary is below the coordinate's rounding
        // (1e-9 x 1e-5 < half an ulp of 500), and a ray going the negative way would stay on
        // the boundary of its cell for ever.
        if crosses_x {
            self.x = if self.dx > 0.0 { self.x.max(fi + 1.0) } else { self.x.min(fi.next_down()) };
        } else {
            self.y = if self.dy > 0.0 { self.y.max(fj + 1.0) } else { self.y.min(fj.next_down()) };
        }
        done
    }

    /// Moves `step` along the ray; `Some(INFINITY)` once past `limit`.
    #[inline(always)]
    fn step(&mut self, step: f64, limit: f64) -> Option<f64> {
        self.t += step;
        if self.t >= limit {
            return Some(f64::INFINITY);
        }
        self.x += step * self.dx;
        self.y += step * self.dy;
        None
    }
}

/// The Hokuyo UTM-30LX as mounted on the seed's TurtleBot (seed `maps/stage/turtlebot/hokuyo.inc`,
/// world file `pose [0.13 0 0 0]`) and as the issue specifies it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaserSpec {
    /// Number of beams (1080).
    pub beams: usize,
    /// Angle of beam 0 relative to the robot heading, radians (-135 deg).
    pub angle_min: f64,
    /// Angle between beams, radians (0.25 deg).
    pub angle_increment: f64,
    /// Mounting offset ahead of the robot centre, metres (0.13).
    pub forward_offset: f64,
    /// Range reported for a beam that hits nothing, metres (30, the UTM-30LX's rated range).
    pub max_range: f64,
}

impl LaserSpec {
    /// The UTM-30LX in ROS order: 1080 beams, -135 deg to +134.75 deg, 0.13 m ahead, 30 m.
    pub const UTM30LX: LaserSpec = LaserSpec {
        beams: laser::BEAMS,
        angle_min: laser::ANGLE_MIN,
        angle_increment: laser::ANGLE_INCREMENT,
        forward_offset: laser::OFFSET,
        max_range: laser::MAX_RANGE,
    };

    /// The seed's simulated laser as Stage 4.1.1 traces it (seed `maps/stage/turtlebot/hokuyo.inc`:
    /// `fov 270.0`, `samples 1080`, `range [0.0 60.0]`; Stage's `model_ranger.cc` puts the
    /// first and last beams at -fov/2 and +fov/2, so beams are 270/1079 deg apart, not 0.25).
    pub const STAGE_SEED: LaserSpec = LaserSpec {
        beams: laser::BEAMS,
        angle_min: laser::ANGLE_MIN,
        angle_increment: 270.0 / 1079.0 * std::f64::consts::PI / 180.0,
        forward_offset: laser::OFFSET,
        max_range: 60.0,
    };

    /// Map-frame position of the laser for a robot centre pose (x, y, heading).
    pub fn origin(&self, pose: [f64; 3]) -> [f64; 2] {
        let [x, y, heading] = pose;
        [x + self.forward_offset * heading.cos(), y + self.forward_offset * heading.sin()]
    }

    /// Writes the scan of a robot at `pose` into `ranges` (length `beams`).
    ///
    /// Beam directions are produced by rotating the previous one by the angle increment (two
    /// multiply-adds instead of a sine and a cosine per beam); after 1080 rotations the
    /// direction is off by about 1e-13 rad.
    pub fn scan(&self, caster: &RayCaster, pose: [f64; 3], ranges: &mut [f32]) {
        self.scan_beams(caster, pose, 0..self.beams, ranges);
    }

    /// [`LaserSpec::scan`] restricted to the beams in `window`; the other entries of `ranges`
    /// are left as they are. The beam directions are stepped exactly as in a full scan, so a
    /// beam reads the same range either way.
    pub fn scan_beams(&self, caster: &RayCaster, pose: [f64; 3], window: Range<usize>, ranges: &mut [f32]) {
        let beams = window.end.saturating_sub(window.start);
        self.cast_groups(caster, pose, window.start, beams, 1, None, ranges);
    }

    /// What a min-pooling observation reads of the scan, for less work: the `plan`'s sectors
    /// (`sectors` groups of `beams_per_sector` beams from `first_beam`), each beam cast only as far as the nearest
    /// return found so far in its sector, and no farther than `cap` (the observation's
    /// `range_max`, beyond which every range pools to the same value).
    ///
    /// The minimum of each sector, taken together with `cap`, is bit-identical to that of a
    /// full scan: a ray's path does not depend on how far it may go, so a ray that returns
    /// before the cut-off returns exactly what the full scan reads, and one that would return
    /// beyond it reads the cut-off, which is not below the sector's minimum. Each other
    /// entry is that cut-off: a lower bound of its beam's range, not the range. Counts of
    /// bad readings are the same too: the cut-off stays at or above the Hokuyo's error-code
    /// limit, so a cut ray reads a valid distance, as its full range would.
    pub fn scan_sector_minimums(
        &self,
        caster: &RayCaster,
        pose: [f64; 3],
        plan: PoolingPlan,
        cap: f64,
        ranges: &mut [f32],
    ) {
        let PoolingPlan { first_beam, beams_per_sector, sectors } = plan;
        self.cast_groups(caster, pose, first_beam, beams_per_sector, sectors, Some(cap), ranges);
    }

    /// Casts `groups` consecutive groups of `group_len` beams from beam `start` into `ranges`
    /// (clipped to the scan). With `cut_off`, each group's rays go no farther than its
    /// nearest return so far (starting from `cut_off`); without, every ray goes to
    /// `max_range`.
    #[allow(clippy::too_many_arguments)]
    fn cast_groups(
        &self,
        caster: &RayCaster,
        pose: [f64; 3],
        start: usize,
        group_len: usize,
        groups: usize,
        cut_off: Option<f64>,
        ranges: &mut [f32],
    ) {
        let origin = self.origin(pose);
        let (sin_a, cos_a) = (pose[2] + self.angle_min).sin_cos();
        let (sin_inc, cos_inc) = self.angle_increment.sin_cos();
        let mut direction = [cos_a, sin_a];
        let mut next = || {
            let d = direction;
            let [c, s] = d;
            direction = [c * cos_inc - s * sin_inc, s * cos_inc + c * sin_inc];
            d
        };
        let end = start.saturating_add(group_len.saturating_mul(groups)).min(self.beams).min(ranges.len());
        let start = start.min(end);
        for _ in 0..start {
            next();
        }
        // A reading below the Hokuyo's error-code limit is invalid, not near, so a reach stops
        // there: a cut ray then reads a valid distance, as its full range would.
        let floor = cut_off.map(|_| f64::from(HOKUYO_ERROR_CODE_LIMIT_M));
        for group in ranges[start..end].chunks_mut(group_len.max(1)) {
            let mut reach = cut_off.map_or(self.max_range, |c| c.min(self.max_range));
            let mut chunks = group.chunks_exact_mut(LANES);
            for chunk in &mut chunks {
                let directions: [[f64; 2]; LANES] = std::array::from_fn(|_| next());
                reach = cast_into(caster, origin, directions, reach, floor, chunk);
            }
            for r in chunks.into_remainder() {
                reach = cast_into(caster, origin, [next()], reach, floor, std::slice::from_mut(r));
            }
        }
    }
}

/// Casts `directions` from `origin` within `reach` into `out` ([`RayCaster::trace`]), and
/// returns the reach of the rays that follow: with a `nearest_floor`, the nearest return so
/// far, else `reach` unchanged.
fn cast_into<const N: usize>(
    caster: &RayCaster,
    origin: [f64; 2],
    directions: [[f64; 2]; N],
    reach: f64,
    nearest_floor: Option<f64>,
    out: &mut [f32],
) -> f64 {
    let (ranges, reach) = caster.trace(origin, directions, reach, nearest_floor);
    for (r, range) in out.iter_mut().zip(ranges) {
        *r = range as f32;
    }
    reach
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::Cell;

    #[test]
    fn a_ray_almost_along_an_axis_leaves_a_boundary_it_starts_on() {
        // Exact traversal everywhere (jump 0), a blocked row at y in [50, 51). The ray starts on
        // the boundary x = 300 going up and very slightly left: the nudge alone would leave x
        // at 300.0 (its move, 1e-15, is below half an ulp of 300) and the ray stuck there.
        let stride = 400;
        let mut table = vec![0.0f32; stride * 60];
        table[50 * stride..51 * stride].fill(-2.0);
        let dx: f64 = -1e-6;
        let dy = (1.0 - dx * dx).sqrt();
        let mut lane = Lane::new(300.0, 10.5, dx, dy);
        let hit = (0..10_000).find_map(|_| lane.advance(&table, stride, 1e3)).expect("the ray never arrived");
        // Exact: the row's face at y = 50, 39.5 / dy along the ray.
        assert!((hit - 39.5 / dy).abs() < 1e-6, "{hit}");
    }

    #[test]
    fn a_window_of_beams_reads_what_the_full_scan_reads_there() {
        let caster = RayCaster::new(room());
        let laser = LaserSpec::UTM30LX;
        let pose = [2.3, 1.1, 0.7];
        let mut full = vec![0.0f32; laser.beams];
        laser.scan(&caster, pose, &mut full);
        let mut part = vec![-1.0f32; laser.beams];
        laser.scan_beams(&caster, pose, 180..901, &mut part);
        assert_eq!(&part[180..901], &full[180..901]);
        assert!(part[..180].iter().chain(&part[901..]).all(|&r| r == -1.0), "outside untouched");
    }

    /// A 10 m x 8 m room at 0.05 m with a one-cell wall all around, origin (-1, -2).
    fn room() -> Grid {
        let (w, h) = (200, 160);
        let mut grid = Grid::free(w, h, 0.05, [-1.0, -2.0]);
        for i in 0..w {
            grid.set(i, 0, Cell::Occupied);
            grid.set(i, h - 1, Cell::Occupied);
        }
        for j in 0..h {
            grid.set(0, j, Cell::Occupied);
            grid.set(w - 1, j, Cell::Occupied);
        }
        grid
    }

    #[test]
    fn axis_and_diagonal_rays_hit_the_wall_faces() {
        let caster = RayCaster::new(room());
        // Free interior: x in [-0.95, 8.95), y in [-1.95, 5.95).
        let p = [2.0, 1.0];
        let cases = [(0.0, 6.95), (90.0, 4.95), (180.0, 2.95), (270.0, 2.95)];
        for (deg, expected) in cases {
            let r = caster.cast(p, f64::to_radians(deg), 30.0);
            assert!((r - expected).abs() < 1e-6, "{deg} deg: {r}");
        }
        // 45 deg: reaches y = 5.95 at x = 6.95 < 8.95, so the distance is 4.95 * sqrt 2.
        let r = caster.cast(p, f64::to_radians(45.0), 30.0);
        assert!((r - 4.95 * std::f64::consts::SQRT_2).abs() < 1e-6, "{r}");
        // An arbitrary angle against the analytic intersection with x = 8.95.
        let a: f64 = 0.3;
        let expected = (8.95 - 2.0) / a.cos();
        assert!((caster.cast(p, a, 30.0) - expected).abs() < 1e-6);
        assert_eq!(caster.cast(p, 0.0, 5.0), 5.0, "max range caps");
        assert_eq!(caster.cast([-0.99, 1.0], 0.0, 30.0), 0.0, "inside a wall");
    }

    #[test]
    fn pillar_is_seen_at_its_face() {
        let mut grid = room();
        for i in 100..104 {
            for j in 60..64 {
                grid.set(i, j, Cell::Occupied); // x in [4, 4.2), y in [1, 1.2)
            }
        }
        let caster = RayCaster::new(grid);
        let r = caster.cast([2.0, 1.1], 0.0, 30.0);
        assert!((r - 2.0).abs() < 1e-6, "{r}");
    }

    /// Reference: march in steps of res/200 and report the first sample in a blocked cell.
    fn marched(grid: &Grid, origin: [f64; 2], angle: f64, max_range: f64) -> f64 {
        let step = grid.resolution() / 200.0;
        let mut t = 0.0;
        while t < max_range {
            let (i, j) = grid.cell_of(origin[0] + t * angle.cos(), origin[1] + t * angle.sin());
            if grid.is_blocked(i, j) {
                return t;
            }
            t += step;
        }
        max_range
    }

    #[test]
    fn agrees_with_fine_marching_on_a_cluttered_grid_and_never_passes_a_blocked_cell() {
        let mut grid = room();
        let mut state = 99u64;
        for _ in 0..400 {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let (i, j) = ((state >> 33) as usize % 200, (state >> 13) as usize % 160);
            grid.set(i, j, Cell::Occupied);
        }
        let caster = RayCaster::new(grid.clone());
        let res = grid.resolution();
        let (mut within, mut total) = (0, 0);
        for k in 0..3000 {
            let origin = [-0.5 + (k % 37) as f64 * 0.24, -1.5 + (k % 29) as f64 * 0.25];
            if grid.is_blocked(grid.cell_of(origin[0], origin[1]).0, grid.cell_of(origin[0], origin[1]).1) {
                continue;
            }
            let angle = k as f64 * 0.7137;
            let r = caster.cast(origin, angle, 30.0);
            let reference = marched(&grid, origin, angle, 30.0);
            total += 1;
            if (r - reference).abs() <= res {
                within += 1;
            }
            // Every point strictly before the hit lies in a free cell.
            let mut t = 0.0;
            while t < r - 1e-6 {
                let (i, j) = grid.cell_of(origin[0] + t * angle.cos(), origin[1] + t * angle.sin());
                assert!(!grid.is_blocked(i, j), "beam {k} passes a blocked cell at {t} < {r}");
                t += res / 50.0;
            }
        }
        assert!(within as f64 >= 0.995 * total as f64, "{within} of {total} within one cell");
    }

    #[test]
    fn utm30lx_scan_in_ros_order() {
        let caster = RayCaster::new(room());
        let laser = LaserSpec::UTM30LX;
        let mut ranges = vec![0.0f32; 1080];
        // Robot centre 0.13 m behind (2, 1), heading +x: the laser sits at (2, 1).
        laser.scan(&caster, [1.87, 1.0, 0.0], &mut ranges);
        assert!((ranges[540] - 6.95).abs() < 1e-5, "ahead");
        assert!((ranges[180] - 2.95).abs() < 1e-5, "right (-90 deg)");
        assert!((ranges[900] - 4.95).abs() < 1e-5, "left (+90 deg)");
    }

    #[test]
    fn sector_minimums_equal_the_minimum_of_each_sector_of_the_full_scan() {
        // Cluttered room with single-cell specks (thin obstacles that rays can miss), sectors
        // of 7 beams (not a multiple of the lanes) and of 20, and caps inside and beyond the
        // room, from origins anywhere, also inside walls and specks.
        let mut grid = room();
        let mut state = 7u64;
        for _ in 0..300 {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            grid.set((state >> 33) as usize % 200, (state >> 13) as usize % 160, Cell::Occupied);
        }
        let caster = RayCaster::new(grid);
        let laser = LaserSpec::UTM30LX;
        let plans = [
            PoolingPlan { first_beam: 180, beams_per_sector: 20, sectors: 36 },
            PoolingPlan { first_beam: 3, beams_per_sector: 7, sectors: 150 },
        ];
        let (mut full, mut cut) = (vec![0.0f32; laser.beams], vec![0.0f32; laser.beams]);
        let mut cut_somewhere = false;
        for k in 0..400 {
            let pose = [-1.1 + (k % 41) as f64 * 0.253, -2.1 + (k % 31) as f64 * 0.27, k as f64 * 0.917];
            laser.scan(&caster, pose, &mut full);
            for plan in plans {
                for cap in [1.5, 10.0, 40.0] {
                    laser.scan_sector_minimums(&caster, pose, plan, cap, &mut cut);
                    let window = plan.first_beam..plan.first_beam + plan.sectors * plan.beams_per_sector;
                    for (f, c) in full[window.clone()]
                        .chunks(plan.beams_per_sector)
                        .zip(cut[window].chunks(plan.beams_per_sector))
                    {
                        let pooled = |s: &[f32]| s.iter().fold(cap as f32, |m, &r| m.min(r));
                        assert_eq!(pooled(f).to_bits(), pooled(c).to_bits(), "pose {pose:?} cap {cap}");
                        // Every entry is a lower bound of its beam's range (or the range).
                        assert!(f.iter().zip(c).all(|(f, c)| c <= f), "pose {pose:?} cap {cap}");
                        cut_somewhere |= f.iter().zip(c).any(|(f, c)| c < f);
                    }
                }
            }
        }
        assert!(cut_somewhere, "no ray was ever cut short: the test exercises nothing");
    }
}
