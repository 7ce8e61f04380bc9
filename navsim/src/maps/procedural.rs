//! The building blocks every procedural family draws with: a seeded die, a placer that keeps
//! clearances, noisy blobs, and a partition of a floor into rooms with doors. Both the simple
//! families ([`super::generate`]) and the buildings ([`super::buildings`]) use them.

use super::connectivity::{DiscStencil, collision_mask};
use super::draw::{Shape, cells_in, fill};
use crate::sim::{Cell, Grid};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Cell side of every procedural map, metres: map_server's usual 5 cm, as real SLAM maps have.
pub const RESOLUTION: f64 = 0.05;

/// Uniform numbers from ChaCha8, computed here rather than by `rand`'s distributions so that a
/// seed's map cannot change with a `rand` release.
pub(crate) struct Dice(ChaCha8Rng);

impl Dice {
    /// Numbers for `seed`; each `stream` (e.g. a family) gets an independent sequence.
    pub(crate) fn new(seed: u64, stream: u64) -> Dice {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Dice(rng)
    }

    /// Uniform in [lo, hi).
    pub(crate) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }

    /// Uniform in 0..n (n > 0), by multiply-shift (bias below 2^-32 for our n).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.0.next_u64()) * n as u128) >> 64) as usize
    }

    /// True with probability `p`.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }
}

/// Places obstacles that keep a clearance from everything already drawn (and from the map's
/// edge), so that the free space stays connected with gaps of at least the clearance.
pub(crate) struct Placer {
    grid: Grid,
    /// Cells within the clearance of an obstacle: no new obstacle may cover them.
    forbidden: Vec<bool>,
    disc: DiscStencil,
}

impl Placer {
    pub(crate) fn new(grid: Grid, clearance: f64) -> Placer {
        let forbidden = collision_mask(&grid, clearance);
        Placer { disc: DiscStencil::new(clearance, grid.resolution()), grid, forbidden }
    }

    /// Draws `shape` if none of its cells is within the clearance of an obstacle; returns
    /// whether it did.
    pub(crate) fn place(&mut self, shape: &Shape) -> bool {
        let cells = cells_in(&self.grid, shape);
        let width = self.grid.width();
        if cells.is_empty() || cells.iter().any(|&(i, j)| self.forbidden[j * width + i]) {
            return false;
        }
        let height = self.grid.height();
        for &(i, j) in &cells {
            self.grid.set(i, j, Cell::Occupied);
            self.disc.paint(&mut self.forbidden, width, height, i, j);
        }
        true
    }

    /// Keeps obstacles out of `shape` (e.g. the way through a door).
    pub(crate) fn forbid(&mut self, shape: &Shape) {
        for (i, j) in cells_in(&self.grid, shape) {
            self.forbidden[j * self.grid.width() + i] = true;
        }
    }

    /// A uniformly random point of the map at least `margin` inside its edges.
    pub(crate) fn point(&self, dice: &mut Dice, margin: f64) -> [f64; 2] {
        let [x0, y0, x1, y1] = self.grid.bounds();
        [dice.uniform(x0 + margin, x1 - margin), dice.uniform(y0 + margin, y1 - margin)]
    }

    pub(crate) fn into_grid(self) -> Grid {
        self.grid
    }
}

/// A noisy blob of mean radius `radius`: a few random low harmonics give it a lumpy outline,
/// and per-vertex jitter a rough edge (the paper's "blobs" test map).
pub(crate) fn noisy_blob(dice: &mut Dice, centre: [f64; 2], radius: f64) -> Shape {
    const VERTICES: usize = 48;
    let harmonics: Vec<(f64, f64, f64)> = (2..=5)
        .map(|k| (f64::from(k), dice.uniform(0.0, 0.35 / f64::from(k)), dice.uniform(0.0, TAU)))
        .collect();
    let radii = (0..VERTICES)
        .map(|v| {
            let theta = TAU * v as f64 / VERTICES as f64;
            let lumps: f64 = harmonics.iter().map(|&(k, a, phase)| a * (k * theta + phase).cos()).sum();
            radius * (1.0 + lumps + dice.uniform(-0.08, 0.08)).max(0.3)
        })
        .collect();
    Shape::Blob { centre, radii }
}

/// An axis-aligned rectangle of the map, metres.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Area {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Area {
    pub(crate) fn size(&self, axis: usize) -> f64 {
        self.max[axis] - self.min[axis]
    }

    pub(crate) fn overlaps(&self, other: &Area) -> bool {
        (0..2).all(|a| self.min[a] < other.max[a] && other.min[a] < self.max[a])
    }
}

/// How [`partition`] divides a floor into rooms.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RoomRules {
    /// Wall thickness, metres.
    pub wall: f64,
    /// No room narrower than this, metres.
    pub min_room: f64,
    /// A room longer than this is always divided further, metres.
    pub max_room: f64,
    /// Probability that a room which may stay whole does.
    pub keep: f64,
    /// Door width range, metres.
    pub door: [f64; 2],
}

/// Rooms and the surroundings of their doors (0.6 m around each door, where nothing may be
/// placed).
pub(crate) struct Partition {
    pub rooms: Vec<Area>,
    pub door_zones: Vec<Area>,
}

/// Divides `inner` into rooms (binary space partition): each dividing wall gets one door, so
/// the rooms form a tree, and no later wall crosses a door's surroundings.
pub(crate) fn partition(grid: &mut Grid, inner: Area, rules: &RoomRules, dice: &mut Dice) -> Partition {
    let RoomRules { wall: thickness, min_room, max_room, keep, door: [narrowest, widest] } = *rules;
    let mut pending = vec![inner];
    let mut rooms = Vec::new();
    let mut door_zones: Vec<Area> = Vec::new();
    while let Some(area) = pending.pop() {
        // Cut across the longer side: always when the room is too big, sometimes otherwise.
        let axis = if area.size(0) >= area.size(1) { 0 } else { 1 };
        let long = area.size(axis);
        let splittable = long >= 2.0 * min_room + thickness;
        if !splittable || (long <= max_room && dice.chance(keep)) {
            rooms.push(area);
            continue;
        }
        let other = 1 - axis;
        let split = (0..20).find_map(|_| {
            let at = dice.uniform(area.min[axis] + min_room, area.max[axis] - min_room);
            let mut wall = area;
            wall.min[axis] = at - thickness / 2.0;
            wall.max[axis] = at + thickness / 2.0;
            (!door_zones.iter().any(|zone| zone.overlaps(&wall))).then_some((at, wall))
        });
        let Some((at, wall)) = split else {
            rooms.push(area);
            continue;
        };
        fill(grid, &Shape::aabb(wall.min, wall.max), Cell::Occupied);
        let width = dice.uniform(narrowest, widest);
        let start = dice.uniform(area.min[other] + 0.3, area.max[other] - 0.3 - width);
        let mut door = wall;
        door.min[other] = start;
        door.max[other] = start + width;
        fill(grid, &Shape::aabb(door.min, door.max), Cell::Free);
        let mut zone = door;
        for a in 0..2 {
            zone.min[a] -= 0.6;
            zone.max[a] += 0.6;
        }
        door_zones.push(zone);
        let (mut low, mut high) = (area, area);
        low.max[axis] = at - thickness / 2.0;
        high.min[axis] = at + thickness / 2.0;
        pending.extend([low, high]);
    }
    Partition { rooms, door_zones }
}
