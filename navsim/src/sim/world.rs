//! A map prepared for simulation: ray caster, navigation mask and the spawn regions from which
//! episodes draw their start and target.

use super::grid::Grid;
use super::navigation::CoarseMask;
use super::raycast::RayCaster;
use super::robot::Pose;
use rand::{Rng, RngExt};
use std::f64::consts::PI;

/// Clearance from obstacles of every start and target, metres: the seed samples from its
/// free map dilated by ceil(0.3/0.1) = 3 cells (seed `utils/map.py` l.72-101).
pub const SPAWN_CLEARANCE: f64 = 0.3;

/// Draws before a map is declared to have no valid start/target pair.
const MAX_DRAWS: usize = 10_000;

/// Why no episode could be drawn.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SpawnError {
    /// The map has no two cells with the required clearance in one connected region.
    NoValidPair {
        /// Map name.
        map: String,
    },
}

impl std::fmt::Display for SpawnError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SpawnError::NoValidPair { map } => write!(
                f,
                "map {map} has no start/target pair with {SPAWN_CLEARANCE} m clearance in one connected region"
            ),
        }
    }
}

impl std::error::Error for SpawnError {}

/// Cells far enough from obstacles to spawn in, labelled by 4-connected region.
#[derive(Clone, Debug)]
struct SpawnRegions {
    /// (i, j) of every spawn cell.
    cells: Vec<(i64, i64)>,
    /// Indices into `cells`, one list per connected region.
    regions: Vec<Vec<usize>>,
    /// Region of each cell of `cells`.
    region_of: Vec<usize>,
}

impl SpawnRegions {
    /// The cells every point of which is at least `clearance` from obstacles.
    fn new(caster: &RayCaster, clearance: f64) -> Self {
        let grid = caster.grid();
        let (w, h) = (grid.width(), grid.height());
        // A point anywhere in the cell keeps clearance - res·sqrt(2)/2 from obstacles.
        let half_diagonal = grid.resolution() * std::f64::consts::FRAC_1_SQRT_2;
        let ok = |i: i64, j: i64| f64::from(caster.field().at(i, j)) - half_diagonal >= clearance;
        let mut index = vec![usize::MAX; w * h];
        let mut cells = Vec::new();
        for j in 0..h as i64 {
            for i in 0..w as i64 {
                if ok(i, j) {
                    index[j as usize * w + i as usize] = cells.len();
                    cells.push((i, j));
                }
            }
        }
        let mut region_of = vec![usize::MAX; cells.len()];
        let mut regions = Vec::new();
        let mut stack = Vec::new();
        for seed in 0..cells.len() {
            if region_of[seed] != usize::MAX {
                continue;
            }
            let label = regions.len();
            let mut members = Vec::new();
            region_of[seed] = label;
            stack.push(seed);
            while let Some(c) = stack.pop() {
                members.push(c);
                let (i, j) = cells[c];
                for (ni, nj) in [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)] {
                    if ni < 0 || nj < 0 || ni >= w as i64 || nj >= h as i64 {
                        continue;
                    }
                    let n = index[nj as usize * w + ni as usize];
                    if n != usize::MAX && region_of[n] == usize::MAX {
                        region_of[n] = label;
                        stack.push(n);
                    }
                }
            }
            regions.push(members);
        }
        SpawnRegions { cells, regions, region_of }
    }
}

/// A map ready for episodes.
#[derive(Clone, Debug)]
pub struct World {
    name: String,
    caster: RayCaster,
    navigation: CoarseMask,
    spawn: SpawnRegions,
}

impl World {
    /// Prepares a map: distance field, ray caster, the seed's Dijkstra mask, spawn regions.
    pub fn new(name: impl Into<String>, grid: Grid) -> Self {
        let navigation = CoarseMask::seed(&grid);
        let caster = RayCaster::new(grid);
        let spawn = SpawnRegions::new(&caster, SPAWN_CLEARANCE);
        World { name: name.into(), caster, navigation, spawn }
    }

    /// Map name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The ray caster (and through it the grid and its distance field).
    pub fn caster(&self) -> &RayCaster {
        &self.caster
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        self.caster.grid()
    }

    /// The seed's 0.1 m Dijkstra mask.
    pub fn navigation(&self) -> &CoarseMask {
        &self.navigation
    }

    /// Number of spawn cells.
    pub fn spawn_cells(&self) -> usize {
        self.spawn.cells.len()
    }

    /// A uniformly random point of a spawn cell.
    fn point_in(&self, cell: usize, rng: &mut impl Rng) -> [f64; 2] {
        let (i, j) = self.spawn.cells[cell];
        let res = self.grid().resolution();
        let [ox, oy] = self.grid().origin();
        [ox + (i as f64 + rng.random::<f64>()) * res, oy + (j as f64 + rng.random::<f64>()) * res]
    }

    /// A start pose and a target: the start uniform over spawn cells, the target uniform over
    /// the other spawn cells of the start's connected region, the heading uniform in [-pi, pi).
    pub fn draw_pair(&self, rng: &mut impl Rng) -> Result<(Pose, [f64; 2]), SpawnError> {
        if !self.spawn.cells.is_empty() {
            for _ in 0..MAX_DRAWS {
                let start = rng.random_range(0..self.spawn.cells.len());
                let region = &self.spawn.regions[self.spawn.region_of[start]];
                if region.len() < 2 {
                    continue;
                }
                let target = region[rng.random_range(0..region.len())];
                if target == start {
                    continue;
                }
                let [x, y] = self.point_in(start, rng);
                let heading = rng.random_range(-PI..PI);
                return Ok(([x, y, heading], self.point_in(target, rng)));
            }
        }
        Err(SpawnError::NoValidPair { map: self.name.clone() })
    }

    /// `count` start poses and targets for evaluation in buildings: both uniform over the
    /// largest connected region of points `clearance` from obstacles, at least `min_distance`
    /// apart, the heading uniform in [-pi, pi).
    pub fn pairs_in_largest_region(
        &self,
        count: usize,
        clearance: f64,
        min_distance: f64,
        rng: &mut impl Rng,
    ) -> Result<Vec<(Pose, [f64; 2])>, SpawnError> {
        let regions = SpawnRegions::new(&self.caster, clearance);
        let no_pair = || SpawnError::NoValidPair { map: self.name.clone() };
        let largest =
            regions.regions.iter().max_by_key(|r| r.len()).filter(|r| r.len() >= 2).ok_or_else(no_pair)?;
        let res = self.grid().resolution();
        let [ox, oy] = self.grid().origin();
        let point = |rng: &mut dyn rand::Rng| {
            let (i, j) = regions.cells[largest[rng.random_range(0..largest.len())]];
            [ox + (i as f64 + rng.random::<f64>()) * res, oy + (j as f64 + rng.random::<f64>()) * res]
        };
        let mut pairs = Vec::with_capacity(count);
        for _ in 0..count {
            let pair = (0..MAX_DRAWS).find_map(|_| {
                let (start, target) = (point(rng), point(rng));
                let far = (start[0] - target[0]).hypot(start[1] - target[1]) >= min_distance;
                far.then(|| ([start[0], start[1], rng.random_range(-PI..PI)], target))
            });
            pairs.push(pair.ok_or_else(no_pair)?);
        }
        Ok(pairs)
    }

    /// Whether a point lies in a spawn cell.
    pub fn is_spawnable(&self, x: f64, y: f64) -> bool {
        let (i, j) = self.grid().cell_of(x, y);
        let half_diagonal = self.grid().resolution() * std::f64::consts::FRAC_1_SQRT_2;
        f64::from(self.caster.field().at(i, j)) - half_diagonal >= SPAWN_CLEARANCE
    }

    /// Whether two points lie in spawn cells of the same connected region.
    pub fn connected(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let region = |p: [f64; 2]| {
            let cell = self.grid().cell_of(p[0], p[1]);
            self.spawn
                .cells
                .binary_search_by(|&(i, j)| (j, i).cmp(&(cell.1, cell.0)))
                .ok()
                .map(|c| self.spawn.region_of[c])
        };
        matches!((region(a), region(b)), (Some(x), Some(y)) if x == y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::Cell;
    use crate::sim::robot::{RADIUS, collides};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Two 2 m x 4 m rooms side by side, separated by a full wall: no pair may cross it.
    fn two_rooms() -> World {
        let mut grid = Grid::free(100, 80, 0.05, [0.0, 0.0]);
        for j in 0..80 {
            grid.set(49, j, Cell::Occupied);
            grid.set(50, j, Cell::Occupied);
        }
        World::new("two-rooms", grid)
    }

    #[test]
    fn pairs_have_clearance_and_stay_in_one_region() {
        let world = two_rooms();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut left = 0;
        for _ in 0..2000 {
            let (start, target) = world.draw_pair(&mut rng).unwrap();
            assert_eq!(start[0] < 2.45, target[0] < 2.45, "start {start:?} target {target:?}");
            assert!(world.connected([start[0], start[1]], target));
            for p in [[start[0], start[1]], target] {
                assert!(!collides(world.caster(), p[0], p[1]));
                // Clearance to the walls (x = 2.45..2.55 and the border) minus the cell jitter.
                let clearance = (p[0] - 2.45).abs().min((p[0] - 2.55).abs()).min(p[0]).min(5.0 - p[0]);
                assert!(clearance.min(p[1]).min(4.0 - p[1]) >= SPAWN_CLEARANCE - 0.036, "{p:?}");
                assert!(clearance > RADIUS);
            }
            if start[0] < 2.45 {
                left += 1;
            }
            assert!((-PI..PI).contains(&start[2]));
        }
        // Both rooms have the same area: starts split about evenly.
        assert!((800..1200).contains(&left), "{left}");
    }

    #[test]
    fn a_map_without_room_reports_it() {
        let world = World::new("closet", Grid::free(8, 8, 0.05, [0.0, 0.0]));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(world.draw_pair(&mut rng), Err(SpawnError::NoValidPair { map: "closet".into() }));
    }
}
