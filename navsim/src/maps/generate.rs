//! Procedural map families, for training on many maps and for evaluating on maps no model has
//! seen. A map is a function of its family and seed alone.
//!
//! Every family is connected by construction, for a robot that needs gaps of about 0.7 m:
//! - `rooms`: the square is split recursively into rooms (binary space partition); each
//!   dividing wall gets one door of 0.9-1.3 m, so the rooms form a tree, and no later wall may
//!   cross a door's surroundings. Furniture keeps 0.8 m from walls and other furniture, and
//!   out of the doors' surroundings;
//! - `clutter`: free-standing thin walls, noisy blobs, discs and boxes, each kept 0.8 m from
//!   everything else;
//! - `maze`: a perfect maze (randomised depth-first search) on a lattice of 1.6-2.5 m cells,
//!   with some extra walls removed to make loops;
//! - `posts`: obstacle courses of thin posts between two walls ([`super::posts`]), passable
//!   for the Kobuki's footprint with gaps of 0.45-1.2 m.

use super::draw::{Shape, border, fill};
use super::procedural::{Area, Dice, Partition, Placer, RoomRules, noisy_blob, partition};
use super::{Map, buildings, posts, slam};
use crate::sim::{Cell, Grid};
use std::f64::consts::{FRAC_PI_2, TAU};

/// Side of a generated map, metres.
pub const SIDE: f64 = 10.0;
pub use super::procedural::RESOLUTION;
/// Lower-left corner of a generated map: the map spans [-5, 5] in x and y.
pub const ORIGIN: [f64; 2] = [-SIDE / 2.0, -SIDE / 2.0];
/// Thickness of a generated map's outer walls.
const BORDER: f64 = 0.1;

/// A family of generated maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Rooms and doors, with furniture.
    Rooms,
    /// Thin walls, noisy blobs, discs and boxes.
    Clutter,
    /// A maze of corridors.
    Maze,
    /// A home of rooms and doorways, with furniture, as a SLAM map shows it.
    House,
    /// A shop: shelving islands, wall shelves, counters, a back room; as a SLAM map.
    Shop,
    /// A warehouse: pallet racks and narrow aisles, a loading area; as a SLAM map.
    Warehouse,
    /// An open industrial hall with thin pillars and machines; as a SLAM map.
    Hall,
    /// An obstacle course: a field of thin posts between two walls.
    Posts,
}

impl Family {
    /// Every family.
    pub const ALL: [Family; 8] = [
        Family::Rooms,
        Family::Clutter,
        Family::Maze,
        Family::House,
        Family::Shop,
        Family::Warehouse,
        Family::Hall,
        Family::Posts,
    ];

    /// The family's name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Family::Rooms => "rooms",
            Family::Clutter => "clutter",
            Family::Maze => "maze",
            Family::House => "house",
            Family::Shop => "shop",
            Family::Warehouse => "warehouse",
            Family::Hall => "hall",
            Family::Posts => "posts",
        }
    }

    /// The family called `name`.
    pub fn named(name: &str) -> Option<Family> {
        Family::ALL.into_iter().find(|f| f.name() == name)
    }
}

/// The map of `family` for `seed`, named `<family>-<seed>`, at 5 cm. Rooms, clutter and maze
/// are 10 m x 10 m, spanning [-5, 5] in x and y, closed by outer walls; the building families
/// ([`super::buildings`]) are 10-32 m buildings centred on the origin in unknown space, with
/// SLAM artefacts ([`super::slam`]); a posts course is a 14 m x 5 m corridor centred on the
/// origin ([`super::posts`]).
pub fn generate(family: Family, seed: u64) -> Map {
    let mut dice = Dice::new(seed, family as u64);
    let square = || {
        let mut grid =
            Grid::free((SIDE / RESOLUTION) as usize, (SIDE / RESOLUTION) as usize, RESOLUTION, ORIGIN);
        border(&mut grid, BORDER);
        grid
    };
    let building = |draw: fn(&mut Dice) -> Grid, dice: &mut Dice| {
        let mut grid = draw(dice);
        let artefacts = slam::Artefacts::draw(dice);
        slam::apply(&mut grid, &artefacts, dice);
        grid
    };
    let grid = match family {
        Family::Rooms => rooms(square(), &mut dice),
        Family::Clutter => clutter(square(), &mut dice),
        Family::Maze => maze(square(), &mut dice),
        Family::House => building(buildings::house, &mut dice),
        Family::Shop => building(buildings::shop, &mut dice),
        Family::Warehouse => building(buildings::warehouse, &mut dice),
        Family::Hall => building(buildings::hall, &mut dice),
        Family::Posts => posts::course(&mut dice, RESOLUTION),
    };
    Map::from_grid(format!("{}-{seed}", family.name()), grid)
}

/// A map's family from its name: the name before `-SEED` for a generated map (as [`generate`]
/// names them), else the name itself.
pub fn family_of(map: &str) -> &str {
    match map.rsplit_once('-') {
        Some((family, seed)) if seed.parse::<u64>().is_ok() => family,
        _ => map,
    }
}

/// Tries `attempts` random shapes from `make`, keeping those the placer accepts.
fn scatter(
    placer: &mut Placer,
    dice: &mut Dice,
    attempts: usize,
    make: impl Fn(&mut Dice, [f64; 2]) -> Shape,
) {
    for _ in 0..attempts {
        let centre = placer.point(dice, 0.5);
        let shape = make(dice, centre);
        placer.place(&shape);
    }
}

fn clutter(grid: Grid, dice: &mut Dice) -> Grid {
    let mut placer = Placer::new(grid, 0.8);
    let walls = 2 + dice.below(3);
    scatter(&mut placer, dice, 6 * walls, |dice, centre| {
        let length = dice.uniform(1.5, 3.5);
        let angle = if dice.chance(0.6) { FRAC_PI_2 * dice.below(2) as f64 } else { dice.uniform(0.0, TAU) };
        Shape::Rect { centre, half: [length / 2.0, 0.05], angle }
    });
    let attempts = 60 + dice.below(120);
    scatter(&mut placer, dice, attempts, |dice, centre| match dice.below(4) {
        0 => Shape::Disc { centre, radius: dice.uniform(0.15, 0.45) },
        1 => Shape::Rect {
            centre,
            half: [dice.uniform(0.15, 0.5), dice.uniform(0.15, 0.5)],
            angle: dice.uniform(0.0, TAU),
        },
        _ => {
            let radius = dice.uniform(0.2, 0.6);
            noisy_blob(dice, centre, radius)
        }
    });
    placer.into_grid()
}

fn rooms(mut grid: Grid, dice: &mut Dice) -> Grid {
    let inner = Area { min: [ORIGIN[0] + BORDER, ORIGIN[1] + BORDER], max: [-ORIGIN[0] - BORDER; 2] };
    let rules = RoomRules { wall: 0.1, min_room: 2.2, max_room: 4.5, keep: 0.4, door: [0.9, 1.3] };
    let Partition { rooms, door_zones } = partition(&mut grid, inner, &rules, dice);
    let mut placer = Placer::new(grid, 0.8);
    for zone in &door_zones {
        placer.forbid(&Shape::aabb(zone.min, zone.max));
    }
    for room in &rooms {
        // About one piece per 4 m^2, when they fit.
        let pieces = (room.size(0) * room.size(1) / 4.0).ceil() as usize;
        let mut placed = 0;
        for _ in 0..12 * pieces {
            if placed == pieces {
                break;
            }
            let centre = [dice.uniform(room.min[0], room.max[0]), dice.uniform(room.min[1], room.max[1])];
            let shape = if dice.chance(0.7) {
                // Desks, shelves and cabinets, along the room's axes.
                let (a, b) = (dice.uniform(0.25, 0.8), dice.uniform(0.2, 0.4));
                let half = if dice.chance(0.5) { [a, b] } else { [b, a] };
                Shape::Rect { centre, half, angle: 0.0 }
            } else {
                Shape::Disc { centre, radius: dice.uniform(0.2, 0.5) }
            };
            placed += usize::from(placer.place(&shape));
        }
    }
    placer.into_grid()
}

fn maze(mut grid: Grid, dice: &mut Dice) -> Grid {
    let n = 4 + dice.below(3);
    let thickness = dice.uniform(0.1, 0.2);
    // Lattice lines run along the outer walls' centre lines.
    let lo = ORIGIN[0] + BORDER / 2.0;
    let step = (SIDE - BORDER) / n as f64;
    let at = |k: usize| lo + k as f64 * step;
    // Walls between cells: `east[j * n + i]` between (i, j) and (i + 1, j), `north[..]` between
    // (i, j) and (i, j + 1).
    let mut east = vec![true; n * n];
    let mut north = vec![true; n * n];
    let mut visited = vec![false; n * n];
    let mut stack = vec![dice.below(n * n)];
    visited[stack[0]] = true;
    while let Some(&cell) = stack.last() {
        let (i, j) = (cell % n, cell / n);
        let options: Vec<usize> = [
            (i + 1 < n).then(|| cell + 1),
            (i > 0).then(|| cell - 1),
            (j + 1 < n).then(|| cell + n),
            (j > 0).then(|| cell - n),
        ]
        .into_iter()
        .flatten()
        .filter(|&c| !visited[c])
        .collect();
        if options.is_empty() {
            stack.pop();
            continue;
        }
        let next = options[dice.below(options.len())];
        let (low, high) = (cell.min(next), cell.max(next));
        if high == low + 1 {
            east[low] = false
        } else {
            north[low] = false
        }
        visited[next] = true;
        stack.push(next);
    }
    for j in 0..n {
        for i in 0..n {
            let cell = j * n + i;
            // Interior walls only (the border closes the rest); a few go, to make loops.
            if i + 1 < n && east[cell] && !dice.chance(0.12) {
                fill(
                    &mut grid,
                    &Shape::wall([at(i + 1), at(j)], [at(i + 1), at(j + 1)], thickness),
                    Cell::Occupied,
                );
            }
            if j + 1 < n && north[cell] && !dice.chance(0.12) {
                fill(
                    &mut grid,
                    &Shape::wall([at(i), at(j + 1)], [at(i + 1), at(j + 1)], thickness),
                    Cell::Occupied,
                );
            }
        }
    }
    grid
}
