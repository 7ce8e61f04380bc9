//! Building-scale map families, drawn to look like what map_server SLAM maps of real buildings
//! look like (see [`super::slam`] for the scanning artefacts every one of them then gets):
//!
//! - `house`: a 10-16 m x 8-12 m home divided into rooms (binary space partition) with
//!   0.75-0.95 m doorways, furniture against the walls (beds, sofas, cabinets) and standing
//!   (tables with chairs, plants); in three homes of ten one room is unknown, its door
//!   having been closed while the map was made;
//! - `shop`: a 14-22 m x 10-15 m sales floor with rows of shelving islands (1.1-1.8 m aisles,
//!   cross aisles), shelves along the walls, checkout counters and a back room;
//! - `warehouse`: a 20-32 m x 12-20 m hall of pallet racks with narrow aisles (0.9-1.3 m),
//!   solid or drawn as uprights with pallets between them, a loading area with pallets and
//!   pillars, an office;
//! - `hall`: a 22-32 m x 12-18 m open industrial hall with thin pillars on a 4-7 m grid,
//!   machines, partition walls and offices along a wall.
//!
//! Around the building lies unknown space (map_server's -1, an obstacle to the simulator),
//! 1-2.5 m of it, as a SLAM map has. Every free region a robot needs is connected with
//! gaps of at least 0.55 m between furniture and 0.9 m in aisles.

use super::connectivity::DiscStencil;
use super::draw::{Shape, cells_in, fill};
use super::procedural::{Area, Dice, Partition, RESOLUTION, RoomRules, noisy_blob, partition};
use crate::sim::robot::RADIUS;
use crate::sim::{Cell, Grid};
use std::f64::consts::TAU;

/// An empty building of `size` metres, centred on the origin, inside a band of unknown space:
/// the grid, and the free floor inside its outer walls.
fn shell(dice: &mut Dice, size: [f64; 2]) -> (Grid, Area) {
    let margin = dice.uniform(1.0, 2.5);
    let cells = |side: f64| ((side + 2.0 * margin) / RESOLUTION).ceil() as usize;
    let (width, height) = (cells(size[0]), cells(size[1]));
    let origin = [-(size[0] / 2.0 + margin), -(size[1] / 2.0 + margin)];
    let mut grid = Grid::new(width, height, RESOLUTION, origin, vec![Cell::Unknown; width * height]);
    let outline = Area { min: [-size[0] / 2.0, -size[1] / 2.0], max: [size[0] / 2.0, size[1] / 2.0] };
    fill(&mut grid, &Shape::aabb(outline.min, outline.max), Cell::Occupied);
    let wall = dice.uniform(0.1, 0.2);
    let floor = shrink(outline, wall);
    fill(&mut grid, &Shape::aabb(floor.min, floor.max), Cell::Free);
    (grid, floor)
}

/// `area` with `by` metres taken off every side.
fn shrink(area: Area, by: f64) -> Area {
    Area { min: [area.min[0] + by, area.min[1] + by], max: [area.max[0] - by, area.max[1] - by] }
}

/// An axis-aligned box from its corners, in either order.
fn boxed(a: [f64; 2], b: [f64; 2]) -> Shape {
    Shape::aabb([a[0].min(b[0]), a[1].min(b[1])], [a[0].max(b[0]), a[1].max(b[1])])
}

/// Places furniture and fittings. A piece may stand against a wall (`against_wall`) or free
/// (then it keeps the clearance from walls too); every piece keeps the clearance from every
/// other piece and stays out of the kept-out zones (doorways), so the floor stays connected.
/// Fittings (racks, shelving islands) are laid out with their aisles by construction and only
/// stay out of the kept-out zones and the unknown.
struct Furnisher {
    grid: Grid,
    near_walls: Vec<bool>,
    near_furniture: Vec<bool>,
    keep_out: Vec<bool>,
    disc: DiscStencil,
}

impl Furnisher {
    fn new(grid: Grid, clearance: f64) -> Furnisher {
        let near_walls = super::connectivity::collision_mask(&grid, clearance);
        let cells = grid.width() * grid.height();
        Furnisher {
            disc: DiscStencil::new(clearance, grid.resolution()),
            grid,
            near_walls,
            near_furniture: vec![false; cells],
            keep_out: vec![false; cells],
        }
    }

    fn keep_out(&mut self, area: Area) {
        for (i, j) in cells_in(&self.grid, &Shape::aabb(area.min, area.max)) {
            self.keep_out[j * self.grid.width() + i] = true;
        }
    }

    /// Draws `shape` if it fits; returns whether it did.
    fn place(&mut self, shape: &Shape, against_wall: bool) -> bool {
        let cells = cells_in(&self.grid, shape);
        let width = self.grid.width();
        let blocked = |&(i, j): &(usize, usize)| {
            let k = j * width + i;
            self.grid.cell(i, j) != Some(Cell::Free)
                || self.keep_out[k]
                || self.near_furniture[k]
                || (!against_wall && self.near_walls[k])
        };
        if cells.is_empty() || cells.iter().any(blocked) {
            return false;
        }
        self.draw(&cells);
        true
    }

    /// Draws a fitting unless it reaches a kept-out zone or the unknown; returns whether it did.
    fn fit(&mut self, shape: &Shape) -> bool {
        let cells = cells_in(&self.grid, shape);
        let width = self.grid.width();
        let clash = |&(i, j): &(usize, usize)| {
            self.keep_out[j * width + i] || self.grid.cell(i, j) == Some(Cell::Unknown)
        };
        if cells.is_empty() || cells.iter().any(clash) {
            return false;
        }
        self.draw(&cells);
        true
    }

    fn draw(&mut self, cells: &[(usize, usize)]) {
        let (width, height) = (self.grid.width(), self.grid.height());
        for &(i, j) in cells {
            self.grid.set(i, j, Cell::Occupied);
            self.disc.paint(&mut self.near_furniture, width, height, i, j);
        }
    }

    /// A chair next to a table: small, it may stand within the table's clearance, but not
    /// within the clearance of a wall, nor on anything.
    fn place_chair(&mut self, centre: [f64; 2], radius: f64) {
        let cells = cells_in(&self.grid, &Shape::Disc { centre, radius });
        let width = self.grid.width();
        let fits = |&(i, j): &(usize, usize)| {
            let k = j * width + i;
            self.grid.cell(i, j) == Some(Cell::Free) && !self.near_walls[k] && !self.keep_out[k]
        };
        if !cells.is_empty() && cells.iter().all(fits) {
            for &(i, j) in &cells {
                self.grid.set(i, j, Cell::Occupied);
            }
        }
    }
}

/// A `length` x `depth` rectangle against one of `room`'s four walls (chosen at random), at a
/// random place along it.
fn against_a_wall(dice: &mut Dice, room: &Area, length: f64, depth: f64) -> Shape {
    let side = dice.below(4);
    // Sides 0 and 2 are the walls of constant y (the piece runs along x), 1 and 3 of constant x.
    let along = if side.is_multiple_of(2) { 0 } else { 1 };
    let across = 1 - along;
    let start = dice.uniform(room.min[along], (room.max[along] - length).max(room.min[along]));
    let (mut min, mut max) = ([0.0; 2], [0.0; 2]);
    min[along] = start;
    max[along] = start + length;
    if side < 2 {
        min[across] = room.min[across];
        max[across] = room.min[across] + depth;
    } else {
        min[across] = room.max[across] - depth;
        max[across] = room.max[across];
    }
    Shape::aabb(min, max)
}

/// A uniformly random point of `area`, `margin` inside its edges.
fn point_in(dice: &mut Dice, area: &Area, margin: f64) -> [f64; 2] {
    [
        dice.uniform(area.min[0] + margin, (area.max[0] - margin).max(area.min[0] + margin)),
        dice.uniform(area.min[1] + margin, (area.max[1] - margin).max(area.min[1] + margin)),
    ]
}

/// A home: rooms, doorways, furniture.
pub(crate) fn house(dice: &mut Dice) -> Grid {
    let size = [dice.uniform(10.0, 16.0), dice.uniform(8.0, 12.0)];
    let (mut grid, floor) = shell(dice, size);
    let rules = RoomRules {
        wall: dice.uniform(0.1, 0.15),
        min_room: 2.4,
        max_room: 5.0,
        keep: 0.35,
        door: [0.75, 0.95],
    };
    let Partition { rooms, door_zones } = partition(&mut grid, floor, &rules, dice);
    let mut furnisher = Furnisher::new(grid, 0.55);
    for zone in &door_zones {
        furnisher.keep_out(*zone);
    }
    for room in &rooms {
        // About one piece per 5 m^2: beds, sofas, wardrobes and counters against the walls,
        // then tables (with chairs) and plants standing free.
        let pieces = (room.size(0) * room.size(1) / 5.0).ceil() as usize;
        let mut placed = 0;
        for _ in 0..10 * pieces {
            if placed == pieces {
                break;
            }
            let done = match dice.below(5) {
                0 | 1 => {
                    let (length, depth) = (dice.uniform(0.8, 2.2), dice.uniform(0.4, 1.0));
                    let shape = against_a_wall(dice, room, length, depth);
                    furnisher.place(&shape, true)
                }
                2 => {
                    let (length, width) = (dice.uniform(1.9, 2.1), dice.uniform(0.9, 1.6));
                    let shape = against_a_wall(dice, room, width, length);
                    furnisher.place(&shape, true)
                }
                3 => {
                    let centre = point_in(dice, room, 0.6);
                    let (table, reach) = if dice.chance(0.5) {
                        let radius = dice.uniform(0.35, 0.6);
                        (Shape::Disc { centre, radius }, radius)
                    } else {
                        let half = [dice.uniform(0.4, 0.8), dice.uniform(0.3, 0.5)];
                        (Shape::Rect { centre, half, angle: 0.0 }, half[0])
                    };
                    let done = furnisher.place(&table, false);
                    if done {
                        for k in 0..dice.below(5) {
                            let angle = TAU * k as f64 / 4.0 + dice.uniform(-0.3, 0.3);
                            let chair = [
                                centre[0] + (reach + 0.3) * angle.cos(),
                                centre[1] + (reach + 0.3) * angle.sin(),
                            ];
                            let radius = dice.uniform(0.15, 0.22);
                            furnisher.place_chair(chair, radius);
                        }
                    }
                    done
                }
                _ => {
                    let centre = point_in(dice, room, 0.4);
                    let radius = dice.uniform(0.15, 0.35);
                    furnisher.place(&noisy_blob(dice, centre, radius), false)
                }
            };
            placed += usize::from(done);
        }
    }
    let mut grid = furnisher.grid;
    if rooms.len() > 2 && dice.chance(0.3) {
        let closed = rooms[dice.below(rooms.len())];
        fill(&mut grid, &Shape::aabb(closed.min, closed.max), Cell::Unknown);
        // Rooms behind it were never visited while mapping either: what the robot can no
        // longer reach is unknown too.
        unknown_beyond_reach(&mut grid);
    }
    grid
}

/// Makes unknown every free cell the robot could stand on that lies outside the largest region
/// it can drive in.
fn unknown_beyond_reach(grid: &mut Grid) {
    let collides = super::connectivity::collision_mask(grid, RADIUS);
    let space = super::connectivity::free_space(grid, RADIUS);
    let width = grid.width();
    for (k, (&collides, &reached)) in collides.iter().zip(&space.region).enumerate() {
        if !collides && !reached {
            grid.set(k % width, k / width, Cell::Unknown);
        }
    }
}

/// A shop: shelving islands in rows, wall shelves, checkout counters, a back room.
pub(crate) fn shop(dice: &mut Dice) -> Grid {
    let size = [dice.uniform(14.0, 22.0), dice.uniform(10.0, 15.0)];
    let (mut grid, floor) = shell(dice, size);
    // The back room across one short end (x), behind a wall with one door.
    let depth = dice.uniform(2.5, 4.0);
    let back_left = dice.chance(0.5);
    let wall_x = if back_left { floor.min[0] + depth } else { floor.max[0] - depth };
    let thickness = dice.uniform(0.1, 0.15);
    fill(
        &mut grid,
        &boxed([wall_x - thickness / 2.0, floor.min[1]], [wall_x + thickness / 2.0, floor.max[1]]),
        Cell::Occupied,
    );
    let door_width = dice.uniform(0.8, 1.1);
    let door_y = dice.uniform(floor.min[1] + 0.5, floor.max[1] - 0.5 - door_width);
    let door = Area { min: [wall_x - 0.2, door_y], max: [wall_x + 0.2, door_y + door_width] };
    fill(&mut grid, &Shape::aabb(door.min, door.max), Cell::Free);
    let sales = if back_left {
        Area { min: [wall_x + thickness / 2.0, floor.min[1]], max: floor.max }
    } else {
        Area { min: floor.min, max: [wall_x - thickness / 2.0, floor.max[1]] }
    };
    let back = if back_left {
        Area { min: floor.min, max: [wall_x - thickness / 2.0, floor.max[1]] }
    } else {
        Area { min: [wall_x + thickness / 2.0, floor.min[1]], max: floor.max }
    };
    let mut furnisher = Furnisher::new(grid, 0.9);
    furnisher.keep_out(Area {
        min: [door.min[0] - 1.0, door.min[1] - 0.3],
        max: [door.max[0] + 1.0, door.max[1] + 0.3],
    });
    // The front zone (checkouts) along the low y wall, the perimeter aisle, then the islands.
    let front = dice.uniform(2.2, 3.2);
    let perimeter = dice.uniform(1.2, 1.8);
    let block = Area {
        min: [sales.min[0] + perimeter, sales.min[1] + front],
        max: [sales.max[0] - perimeter, sales.max[1] - perimeter],
    };
    let row_depth = dice.uniform(0.6, 1.2);
    let aisle = dice.uniform(1.1, 1.8);
    let rows_along_x = dice.chance(0.5);
    let (across, along) = if rows_along_x { (1, 0) } else { (0, 1) };
    let segment = dice.uniform(4.0, 7.0);
    let cross = dice.uniform(1.2, 2.0);
    let mut at = block.min[across];
    while at + row_depth <= block.max[across] {
        let mut from = block.min[along];
        while from < block.max[along] - 1.0 {
            let to = (from + segment).min(block.max[along]);
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            a[across] = at;
            b[across] = at + row_depth;
            a[along] = from;
            b[along] = to;
            furnisher.fit(&boxed(a, b));
            from = to + cross;
        }
        at += row_depth + aisle;
    }
    // Shelves along the walls of the sales floor, with gaps; counters near the front.
    for _ in 0..12 {
        let (length, depth) = (dice.uniform(1.5, 4.0), dice.uniform(0.4, 0.6));
        let shape = against_a_wall(dice, &sales, length, depth);
        furnisher.place(&shape, true);
    }
    for _ in 0..3 {
        let centre = [dice.uniform(sales.min[0] + 1.5, sales.max[0] - 1.5), sales.min[1] + front / 2.0];
        let half = [dice.uniform(0.6, 1.0), dice.uniform(0.25, 0.35)];
        furnisher.place(&Shape::Rect { centre, half, angle: 0.0 }, false);
    }
    // Stock in the back room: boxes and shelves against its walls.
    for _ in 0..8 {
        let shape = if dice.chance(0.5) {
            let (length, depth) = (dice.uniform(1.0, 3.0), dice.uniform(0.4, 0.8));
            against_a_wall(dice, &back, length, depth)
        } else {
            Shape::square(point_in(dice, &back, 0.8), dice.uniform(0.5, 1.0))
        };
        furnisher.place(&shape, true);
    }
    furnisher.grid
}

/// A warehouse: pallet racks with narrow aisles, a loading area, pillars, an office.
pub(crate) fn warehouse(dice: &mut Dice) -> Grid {
    let size = [dice.uniform(20.0, 32.0), dice.uniform(12.0, 20.0)];
    let (mut grid, floor) = shell(dice, size);
    // An office in the loading area's corner (low y, low x), one door into the hall.
    let office = Area {
        min: floor.min,
        max: [floor.min[0] + dice.uniform(3.0, 5.0), floor.min[1] + dice.uniform(3.0, 4.0)],
    };
    let t = 0.12;
    fill(
        &mut grid,
        &boxed([office.max[0] - t, office.min[1]], [office.max[0], office.max[1]]),
        Cell::Occupied,
    );
    fill(
        &mut grid,
        &boxed([office.min[0], office.max[1] - t], [office.max[0], office.max[1]]),
        Cell::Occupied,
    );
    let door_at = dice.uniform(office.min[0] + 0.4, office.max[0] - 1.4);
    let door = Area {
        min: [door_at, office.max[1] - 0.3],
        max: [door_at + dice.uniform(0.8, 1.0), office.max[1] + 0.1],
    };
    fill(&mut grid, &Shape::aabb(door.min, door.max), Cell::Free);
    let mut furnisher = Furnisher::new(grid, 0.8);
    furnisher.keep_out(Area {
        min: [door.min[0] - 0.3, door.min[1] - 0.8],
        max: [door.max[0] + 0.3, door.max[1] + 1.0],
    });
    // The loading area: a 3-5 m band along the low-y wall; racks fill the rest, in rows along y
    // (perpendicular to the loading area) with a cross aisle when they are long.
    let loading = dice.uniform(3.0, 5.0);
    let racks = Area {
        min: [floor.min[0] + 1.2, floor.min[1] + loading.max(office.size(1) + 1.5)],
        max: [floor.max[0] - 1.2, floor.max[1] - 1.2],
    };
    let depth = dice.uniform(1.0, 1.4);
    let aisle = dice.uniform(0.9, 1.3);
    let uprights = dice.chance(0.4);
    let cross_aisle = (racks.size(1) > 10.0).then(|| {
        let width = dice.uniform(1.8, 2.5);
        let at = dice.uniform(racks.min[1] + 3.0, racks.max[1] - 3.0 - width);
        (at, at + width)
    });
    let mut x = racks.min[0];
    while x + depth <= racks.max[0] {
        let spans = match cross_aisle {
            Some((a, b)) => vec![(racks.min[1], a), (b, racks.max[1])],
            None => vec![(racks.min[1], racks.max[1])],
        };
        for (y0, y1) in spans {
            if uprights {
                rack_of_uprights(&mut furnisher, dice, [x, y0], [x + depth, y1]);
            } else {
                furnisher.fit(&boxed([x, y0], [x + depth, y1]));
            }
        }
        x += depth + aisle;
    }
    // Pillars along the loading area and pallets in it.
    let spacing = dice.uniform(6.0, 10.0);
    let pillar = dice.uniform(0.3, 0.5);
    let y = floor.min[1] + loading - 0.6;
    let mut px = floor.min[0] + spacing / 2.0;
    while px < floor.max[0] - 0.5 {
        furnisher.place(&Shape::square([px, y], pillar), false);
        px += spacing;
    }
    let area = Area { min: floor.min, max: [floor.max[0], floor.min[1] + loading] };
    for _ in 0..12 {
        let centre = point_in(dice, &area, 0.9);
        let side = dice.uniform(0.8, 1.2);
        furnisher
            .place(&Shape::Rect { centre, half: [side / 2.0; 2], angle: dice.uniform(-0.2, 0.2) }, false);
    }
    furnisher.grid
}

/// A rack drawn as a SLAM map shows one whose shelves lie above the laser: uprights (0.1 m)
/// on both faces every 1.8-2.7 m, and pallets between some of them.
fn rack_of_uprights(furnisher: &mut Furnisher, dice: &mut Dice, min: [f64; 2], max: [f64; 2]) {
    let bay = dice.uniform(1.8, 2.7);
    let mut y = min[1];
    while y <= max[1] {
        for x in [min[0] + 0.05, max[0] - 0.05] {
            furnisher.fit(&Shape::square([x, y.min(max[1] - 0.05)], 0.1));
        }
        let next = y + bay;
        if next <= max[1] && dice.chance(0.7) {
            furnisher.fit(&boxed([min[0] + 0.15, y + 0.1], [max[0] - 0.15, next - 0.1]));
        }
        y = next;
    }
}

/// An open hall: thin pillars on a grid, machines, partition walls, offices along a wall.
pub(crate) fn hall(dice: &mut Dice) -> Grid {
    let size = [dice.uniform(22.0, 32.0), dice.uniform(12.0, 18.0)];
    let (mut grid, floor) = shell(dice, size);
    // Offices along the high-y wall: a strip divided into rooms, each with a door.
    let offices = dice.below(3);
    let strip = dice.uniform(3.0, 4.0);
    let mut door_zones = Vec::new();
    if offices > 0 {
        let y = floor.max[1] - strip;
        let width = dice.uniform(3.0, 5.0);
        let x0 = dice.uniform(floor.min[0], floor.max[0] - width * offices as f64);
        for k in 0..offices {
            let a = x0 + width * k as f64;
            let b = a + width;
            fill(&mut grid, &boxed([a, y - 0.06], [b, y + 0.06]), Cell::Occupied);
            for wall_x in [a, b] {
                fill(&mut grid, &boxed([wall_x - 0.06, y], [wall_x + 0.06, floor.max[1]]), Cell::Occupied);
            }
            let door = dice.uniform(a + 0.5, b - 1.5);
            let opening = Area { min: [door, y - 0.2], max: [door + dice.uniform(0.8, 1.0), y + 0.2] };
            fill(&mut grid, &Shape::aabb(opening.min, opening.max), Cell::Free);
            door_zones
                .push(Area { min: [opening.min[0] - 0.3, y - 1.0], max: [opening.max[0] + 0.3, y + 1.0] });
        }
    }
    let mut furnisher = Furnisher::new(grid, 1.0);
    for zone in door_zones {
        furnisher.keep_out(zone);
    }
    // Pillars first (a building's grid), then machines and partitions that keep 1 m from them.
    let (sx, sy) = (dice.uniform(4.0, 7.0), dice.uniform(4.0, 7.0));
    let side = dice.uniform(0.2, 0.4);
    let round = dice.chance(0.4);
    let mut y = floor.min[1] + sy;
    while y < floor.max[1] - 1.0 {
        let mut x = floor.min[0] + sx;
        while x < floor.max[0] - 1.0 {
            let shape = if round {
                Shape::Disc { centre: [x, y], radius: side / 2.0 }
            } else {
                Shape::square([x, y], side)
            };
            furnisher.place(&shape, false);
            x += sx;
        }
        y += sy;
    }
    let machines = 3 + dice.below(6);
    for _ in 0..8 * machines {
        let centre = point_in(dice, &floor, 1.5);
        let shape = match dice.below(3) {
            0 => Shape::Rect { centre, half: [dice.uniform(0.5, 1.5), dice.uniform(0.5, 1.2)], angle: 0.0 },
            1 => {
                let radius = dice.uniform(0.5, 1.2);
                noisy_blob(dice, centre, radius)
            }
            _ => {
                let length = dice.uniform(2.0, 5.0);
                let angle = if dice.chance(0.5) { 0.0 } else { std::f64::consts::FRAC_PI_2 };
                Shape::Rect { centre, half: [length / 2.0, 0.06], angle }
            }
        };
        furnisher.place(&shape, false);
    }
    furnisher.grid
}
