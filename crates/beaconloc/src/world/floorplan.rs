//! Floor plans for the radio channel: walls as segments, rooms with doors,
//! corridors, and the [`Obstacles`] trait through which the simulator asks
//! how much the walls between a beacon and the receiver attenuate.
//!
//! The attenuation model is the multi-wall model: free-space-like path loss
//! plus a fixed loss for each wall the straight line of sight crosses, by
//! wall material (COST 231 multi-wall model, Damosso 1999, section 4.7;
//! ITU-R P.1238 uses the same idea per floor). Walls are 2-D segments in the
//! plan; heights are ignored for walls.

use crate::error::{finite, non_negative, positive, Error, Result};
use crate::Point2;

/// Something that attenuates radio signals between two points of the plan.
///
/// Requires: the result is finite, `>= 0`, and symmetric in `a` and `b`.
/// [`FloorPlan`] implements it with segment walls; an occupancy grid can
/// implement it by walking the grid cells along the segment.
///
/// Reference: COST 231 multi-wall model (Damosso 1999, section 4.7).
pub trait Obstacles {
    /// Total attenuation, dB, of the obstacles on the straight line from `a`
    /// to `b`.
    fn attenuation_db(&self, a: Point2, b: Point2) -> f64;
}

/// Open space: nothing attenuates.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NoObstacles;

impl Obstacles for NoObstacles {
    fn attenuation_db(&self, _a: Point2, _b: Point2) -> f64 {
        0.0
    }
}

/// Wall materials with a typical one-wall loss at 2.4 GHz.
///
/// The values are round numbers in the range published measurements give
/// (e.g. Wilson, "Propagation losses through common building materials,
/// 2.4 GHz vs 5 GHz", Magis Networks 2002; ITU-R P.2040): they set the
/// order of magnitude, not a particular building.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Material {
    /// Plasterboard partition: 3 dB.
    Drywall,
    /// Plain window or glass partition: 2 dB.
    Glass,
    /// Wooden door or panel: 3 dB.
    Wood,
    /// Brick wall: 8 dB.
    Brick,
    /// Reinforced concrete wall: 12 dB.
    Concrete,
    /// Metal sheet or cabinet: 20 dB.
    Metal,
    /// One face of a loaded warehouse rack: 5 dB (a rack crossed through
    /// both faces costs 10 dB).
    Shelf,
}

impl Material {
    /// Every material, for listings.
    pub const ALL: [Material; 7] =
        [Material::Drywall, Material::Glass, Material::Wood, Material::Brick, Material::Concrete, Material::Metal, Material::Shelf];

    /// The one-wall loss, dB.
    pub fn attenuation_db(self) -> f64 {
        match self {
            Material::Drywall => 3.0,
            Material::Glass => 2.0,
            Material::Wood => 3.0,
            Material::Brick => 8.0,
            Material::Concrete => 12.0,
            Material::Metal => 20.0,
            Material::Shelf => 5.0,
        }
    }

    /// The name used in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            Material::Drywall => "drywall",
            Material::Glass => "glass",
            Material::Wood => "wood",
            Material::Brick => "brick",
            Material::Concrete => "concrete",
            Material::Metal => "metal",
            Material::Shelf => "shelf",
        }
    }
}

impl std::str::FromStr for Material {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Material::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| Error::UnknownChoice {
            kind: "wall material",
            given: s.to_string(),
            valid: "drywall, glass, wood, brick, concrete, metal, shelf".into(),
        })
    }
}

/// A straight wall from `a` to `b` that costs `attenuation_db` to cross.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// One end, m.
    pub a: Point2,
    /// The other end, m.
    pub b: Point2,
    /// Loss when the line of sight crosses it, dB.
    pub attenuation_db: f64,
}

impl Wall {
    /// A validated wall: finite ends at least 1 mm apart, finite loss `>= 0`.
    pub fn new(a: Point2, b: Point2, attenuation_db: f64) -> Result<Self> {
        if !a.is_finite() || !b.is_finite() {
            return Err(Error::NonFinite("wall end"));
        }
        non_negative("attenuation_db", attenuation_db)?;
        if a.distance(&b) < 1e-3 {
            return Err(Error::InvalidParameter {
                name: "wall",
                value: format!("({}, {}) - ({}, {})", a.x, a.y, b.x, b.y),
                why: "ends must be at least 1 mm apart",
            });
        }
        Ok(Wall { a, b, attenuation_db })
    }

    /// A wall of a [`Material`].
    pub fn of(material: Material, a: Point2, b: Point2) -> Result<Self> {
        Wall::new(a, b, material.attenuation_db())
    }

    /// True when the segment `p`-`q` crosses this wall.
    ///
    /// The wall is closed at its ends (a line through a wall's end point
    /// crosses it) but the segment is open: an end point lying on the wall,
    /// or a segment running along the wall, does not cross. Computed on the
    /// end points in a fixed order, so `crosses(p, q) == crosses(q, p)`
    /// exactly, rounding included.
    ///
    /// Reference: the orientation test, de Berg et al., Computational
    /// Geometry, 3rd ed., section 2.1.
    pub fn crosses(&self, p: Point2, q: Point2) -> bool {
        let (p, q) = if (p.x, p.y) <= (q.x, q.y) { (p, q) } else { (q, p) };
        let (a, b) = if (self.a.x, self.a.y) <= (self.b.x, self.b.y) { (self.a, self.b) } else { (self.b, self.a) };
        // Bounding boxes first: most walls are far from most lines of sight.
        if p.x.max(q.x) < a.x.min(b.x) || b.x.max(a.x) < p.x.min(q.x) || p.y.max(q.y) < a.y.min(b.y) || a.y.max(b.y) < p.y.min(q.y) {
            return false;
        }
        let d1 = orient(p, q, a);
        let d2 = orient(p, q, b);
        let d3 = orient(a, b, p);
        let d4 = orient(a, b, q);
        // The wall's ends are on different sides of the line p-q (or on it),
        // and p and q are strictly on different sides of the wall's line.
        let wall_straddles = (d1 <= 0.0 && d2 >= 0.0) || (d1 >= 0.0 && d2 <= 0.0);
        let seg_straddles = (d3 < 0.0 && d4 > 0.0) || (d3 > 0.0 && d4 < 0.0);
        wall_straddles && seg_straddles && !(d1 == 0.0 && d2 == 0.0)
    }
}

/// Twice the signed area of the triangle `o, a, b` (> 0: counter-clockwise).
fn orient(o: Point2, a: Point2, b: Point2) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// A side of an axis-aligned room.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The wall at the room's lowest y.
    South,
    /// The wall at the room's highest y.
    North,
    /// The wall at the room's lowest x.
    West,
    /// The wall at the room's highest x.
    East,
}

impl std::str::FromStr for Side {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "south" => Ok(Side::South),
            "north" => Ok(Side::North),
            "west" => Ok(Side::West),
            "east" => Ok(Side::East),
            _ => Err(Error::UnknownChoice { kind: "room side", given: s.to_string(), valid: "south, north, west, east".into() }),
        }
    }
}

/// A gap in a room's wall: on `side`, starting `offset_m` from the side's
/// west (for south and north) or south (for west and east) end, `width_m`
/// wide. A door is open: it attenuates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Door {
    /// Which wall.
    pub side: Side,
    /// Distance of the gap's start from the wall's start, m.
    pub offset_m: f64,
    /// Width of the gap, m.
    pub width_m: f64,
}

/// A named axis-aligned area of the plan (a room or a corridor), for
/// reports ("which room is the robot in").
#[derive(Debug, Clone, PartialEq)]
pub struct Room {
    /// Its name.
    pub name: String,
    /// Lower-left corner, m.
    pub lo: Point2,
    /// Upper-right corner, m.
    pub hi: Point2,
}

impl Room {
    /// True when `p` is inside or on the border.
    pub fn contains(&self, p: Point2) -> bool {
        p.x >= self.lo.x && p.x <= self.hi.x && p.y >= self.lo.y && p.y <= self.hi.y
    }
}

/// Walls and named rooms. Walls are what the radio sees; rooms are labels.
///
/// Reference: COST 231 multi-wall model (Damosso 1999, section 4.7).
///
/// ```
/// use beaconloc::world::{Door, FloorPlan, Material, Obstacles, Side};
/// use beaconloc::Point2;
/// let mut plan = FloorPlan::default();
/// let door = Door { side: Side::East, offset_m: 1.0, width_m: 1.0 };
/// plan.add_room("lab", Point2::new(0.0, 0.0), Point2::new(4.0, 3.0), Material::Brick, &[door]).unwrap();
/// // Out through the east wall: one brick wall; out through the door: nothing.
/// assert_eq!(plan.attenuation_db(Point2::new(2.0, 0.5), Point2::new(6.0, 0.5)), 8.0);
/// assert_eq!(plan.attenuation_db(Point2::new(2.0, 1.5), Point2::new(6.0, 1.5)), 0.0);
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FloorPlan {
    /// The walls.
    pub walls: Vec<Wall>,
    /// Named areas.
    pub rooms: Vec<Room>,
}

impl FloorPlan {
    /// Adds one wall.
    pub fn add_wall(&mut self, wall: Wall) {
        self.walls.push(wall);
    }

    /// Adds a closed axis-aligned room from `lo` to `hi` with walls of
    /// `material`, open where `doors` are.
    ///
    /// Requires `lo < hi` in both coordinates, and every door inside its
    /// side and not overlapping another door on the same side.
    pub fn add_room(&mut self, name: &str, lo: Point2, hi: Point2, material: Material, doors: &[Door]) -> Result<()> {
        self.add_room_db(name, lo, hi, material.attenuation_db(), doors)
    }

    /// [`FloorPlan::add_room`] with a loss in dB instead of a material.
    pub fn add_room_db(&mut self, name: &str, lo: Point2, hi: Point2, attenuation_db: f64, doors: &[Door]) -> Result<()> {
        check_box(lo, hi)?;
        let sides = [
            (Side::South, Point2::new(lo.x, lo.y), Point2::new(hi.x, lo.y)),
            (Side::North, Point2::new(lo.x, hi.y), Point2::new(hi.x, hi.y)),
            (Side::West, Point2::new(lo.x, lo.y), Point2::new(lo.x, hi.y)),
            (Side::East, Point2::new(hi.x, lo.y), Point2::new(hi.x, hi.y)),
        ];
        let mut walls = FloorPlan::default();
        for (side, a, b) in sides {
            let gaps: Vec<(f64, f64)> = doors.iter().filter(|d| d.side == side).map(|d| (d.offset_m, d.width_m)).collect();
            walls.add_wall_with_gaps(a, b, attenuation_db, &gaps)?;
        }
        self.walls.extend(walls.walls);
        self.rooms.push(Room { name: name.to_string(), lo, hi });
        Ok(())
    }

    /// Adds a straight wall from `a` to `b` with openings `gaps`, each
    /// `(offset_m, width_m)` measured from `a` along the wall.
    ///
    /// Requires every gap inside the wall and no two gaps overlapping.
    pub fn add_wall_with_gaps(&mut self, a: Point2, b: Point2, attenuation_db: f64, gaps: &[(f64, f64)]) -> Result<()> {
        Wall::new(a, b, attenuation_db)?;
        let len = a.distance(&b);
        let mut g: Vec<(f64, f64)> = Vec::with_capacity(gaps.len());
        for &(off, w) in gaps {
            finite("door offset_m", off)?;
            positive("door width_m", w)?;
            if off < 0.0 || off + w > len + 1e-9 {
                return Err(Error::InvalidParameter {
                    name: "door",
                    value: format!("offset {off} width {w} on a {len} m wall"),
                    why: "a door must lie within its wall",
                });
            }
            g.push((off, off + w));
        }
        g.sort_by(|x, y| x.0.total_cmp(&y.0));
        if g.windows(2).any(|w| w[1].0 < w[0].1) {
            return Err(Error::InvalidParameter { name: "door", value: format!("{g:?}"), why: "doors on one wall overlap" });
        }
        let at = |s: f64| Point2::new(a.x + (b.x - a.x) * s / len, a.y + (b.y - a.y) * s / len);
        let mut pieces = Vec::new();
        let mut start = 0.0;
        for (g0, g1) in g.into_iter().chain(std::iter::once((len, len))) {
            if g0 - start >= 1e-3 {
                pieces.push(Wall::new(at(start), at(g0), attenuation_db)?);
            }
            start = g1;
        }
        self.walls.extend(pieces);
        Ok(())
    }

    /// Adds a corridor from `lo` to `hi`: walls of `material` along its two
    /// long sides only, open at both ends.
    pub fn add_corridor(&mut self, name: &str, lo: Point2, hi: Point2, material: Material) -> Result<()> {
        check_box(lo, hi)?;
        let att = material.attenuation_db();
        if hi.x - lo.x >= hi.y - lo.y {
            self.walls.push(Wall::new(Point2::new(lo.x, lo.y), Point2::new(hi.x, lo.y), att)?);
            self.walls.push(Wall::new(Point2::new(lo.x, hi.y), Point2::new(hi.x, hi.y), att)?);
        } else {
            self.walls.push(Wall::new(Point2::new(lo.x, lo.y), Point2::new(lo.x, hi.y), att)?);
            self.walls.push(Wall::new(Point2::new(hi.x, lo.y), Point2::new(hi.x, hi.y), att)?);
        }
        self.rooms.push(Room { name: name.to_string(), lo, hi });
        Ok(())
    }

    /// The number of walls the segment `a`-`b` crosses.
    pub fn walls_crossed(&self, a: Point2, b: Point2) -> usize {
        self.walls.iter().filter(|w| w.crosses(a, b)).count()
    }

    /// The first named area containing `p`.
    pub fn room_at(&self, p: Point2) -> Option<&Room> {
        self.rooms.iter().find(|r| r.contains(p))
    }

    /// Checks every wall (finite ends, non-negative finite loss).
    pub fn validate(&self) -> Result<()> {
        for w in &self.walls {
            Wall::new(w.a, w.b, w.attenuation_db)?;
        }
        for r in &self.rooms {
            check_box(r.lo, r.hi)?;
        }
        Ok(())
    }
}

fn check_box(lo: Point2, hi: Point2) -> Result<()> {
    if !lo.is_finite() || !hi.is_finite() {
        return Err(Error::NonFinite("room corner"));
    }
    if !(lo.x < hi.x && lo.y < hi.y) {
        return Err(Error::InvalidParameter {
            name: "room",
            value: format!("({}, {}) - ({}, {})", lo.x, lo.y, hi.x, hi.y),
            why: "the lower-left corner must be below and left of the upper-right one",
        });
    }
    Ok(())
}

impl Obstacles for FloorPlan {
    /// The sum of the losses of the walls the line of sight crosses.
    fn attenuation_db(&self, a: Point2, b: Point2) -> f64 {
        self.walls.iter().filter(|w| w.crosses(a, b)).map(|w| w.attenuation_db).sum()
    }
}

impl<T: Obstacles + ?Sized> Obstacles for &T {
    fn attenuation_db(&self, a: Point2, b: Point2) -> f64 {
        (**self).attenuation_db(a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p(x: f64, y: f64) -> Point2 {
        Point2::new(x, y)
    }

    #[test]
    fn attenuation_counts_every_wall_crossed() {
        let mut plan = FloorPlan::default();
        for i in 0..5 {
            plan.add_wall(Wall::of(Material::Drywall, p(i as f64 + 1.0, -1.0), p(i as f64 + 1.0, 1.0)).unwrap());
        }
        plan.add_wall(Wall::of(Material::Concrete, p(10.0, -1.0), p(10.0, 1.0)).unwrap());
        assert_eq!(plan.walls_crossed(p(0.0, 0.0), p(3.5, 0.0)), 3);
        assert_eq!(plan.attenuation_db(p(0.0, 0.0), p(3.5, 0.0)), 9.0);
        assert_eq!(plan.attenuation_db(p(0.0, 0.0), p(11.0, 0.0)), 5.0 * 3.0 + 12.0);
        // Past the walls' ends, or along one: nothing.
        assert_eq!(plan.attenuation_db(p(0.0, 2.0), p(11.0, 2.0)), 0.0);
        assert_eq!(plan.attenuation_db(p(1.0, -0.5), p(1.0, 0.5)), 0.0);
        // An end on a wall does not cross it.
        assert_eq!(plan.walls_crossed(p(1.0, 0.0), p(1.5, 0.0)), 0);
    }

    #[test]
    fn rooms_have_doors_and_corridors_open_ends() {
        let mut plan = FloorPlan::default();
        let doors = [Door { side: Side::North, offset_m: 1.0, width_m: 1.0 }, Door { side: Side::North, offset_m: 3.0, width_m: 0.5 }];
        plan.add_room("r", p(0.0, 0.0), p(5.0, 4.0), Material::Brick, &doors).unwrap();
        // South, west, east whole; north in three pieces.
        assert_eq!(plan.walls.len(), 6);
        assert_eq!(plan.attenuation_db(p(1.5, 2.0), p(1.5, 6.0)), 0.0);
        assert_eq!(plan.attenuation_db(p(2.5, 2.0), p(2.5, 6.0)), 8.0);
        assert_eq!(plan.attenuation_db(p(3.2, 2.0), p(3.2, 6.0)), 0.0);
        assert_eq!(plan.attenuation_db(p(-1.0, 2.0), p(6.0, 2.0)), 16.0);
        assert_eq!(plan.room_at(p(1.0, 1.0)).unwrap().name, "r");
        let bad = [Door { side: Side::East, offset_m: 3.5, width_m: 1.0 }];
        assert!(plan.add_room("x", p(0.0, 0.0), p(5.0, 4.0), Material::Brick, &bad).is_err());
        let overlap = [Door { side: Side::East, offset_m: 1.0, width_m: 1.0 }, Door { side: Side::East, offset_m: 1.5, width_m: 1.0 }];
        assert!(plan.add_room("x", p(0.0, 0.0), p(5.0, 4.0), Material::Brick, &overlap).is_err());
        let mut c = FloorPlan::default();
        c.add_corridor("c", p(0.0, 0.0), p(20.0, 1.5), Material::Concrete).unwrap();
        assert_eq!(c.attenuation_db(p(-5.0, 0.75), p(25.0, 0.75)), 0.0);
        assert_eq!(c.attenuation_db(p(5.0, 0.75), p(5.0, 5.0)), 12.0);
        assert!("granite".parse::<Material>().is_err());
        assert_eq!("shelf".parse::<Material>().unwrap(), Material::Shelf);
    }

    #[test]
    fn bad_walls_are_refused() {
        assert!(Wall::new(p(0.0, 0.0), p(0.0, 0.0), 1.0).is_err());
        assert!(Wall::new(p(0.0, 0.0), p(1.0, 0.0), -1.0).is_err());
        assert!(Wall::new(p(f64::NAN, 0.0), p(1.0, 0.0), 1.0).is_err());
        assert!(FloorPlan::default().add_room("r", p(1.0, 0.0), p(0.0, 1.0), Material::Wood, &[]).is_err());
    }

    fn pt() -> impl Strategy<Value = Point2> {
        (-20.0..20.0f64, -20.0..20.0f64).prop_map(|(x, y)| Point2::new(x, y))
    }

    /// The crossing computed independently, by solving
    /// `p + t (q - p) = a + s (b - a)`; `None` when it is too close to
    /// degenerate to tell.
    fn crossing_by_parameters(w: &Wall, p: Point2, q: Point2) -> Option<bool> {
        let r = (q.x - p.x, q.y - p.y);
        let s = (w.b.x - w.a.x, w.b.y - w.a.y);
        let den = r.0 * s.1 - r.1 * s.0;
        if den.abs() < 1e-6 {
            return None;
        }
        let qp = (w.a.x - p.x, w.a.y - p.y);
        let t = (qp.0 * s.1 - qp.1 * s.0) / den;
        let u = (qp.0 * r.1 - qp.1 * r.0) / den;
        let eps = 1e-6;
        if [t, u].iter().any(|v| (v.abs() < eps) || ((v - 1.0).abs() < eps)) {
            return None;
        }
        Some(t > 0.0 && t < 1.0 && u > 0.0 && u < 1.0)
    }

    proptest! {
        #[test]
        fn attenuation_is_symmetric_and_additive(walls in prop::collection::vec((pt(), pt(), 0.0..20.0f64), 0..12), a in pt(), b in pt()) {
            let mut plan = FloorPlan::default();
            for (p0, p1, db) in walls {
                if let Ok(w) = Wall::new(p0, p1, db) {
                    plan.add_wall(w);
                }
            }
            prop_assert_eq!(plan.attenuation_db(a, b), plan.attenuation_db(b, a));
            prop_assert_eq!(plan.walls_crossed(a, b), plan.walls_crossed(b, a));
            let mut expected = 0.0;
            for w in &plan.walls {
                if let Some(c) = crossing_by_parameters(w, a, b) {
                    prop_assert_eq!(w.crosses(a, b), c, "wall {:?}", w);
                }
                if w.crosses(a, b) {
                    expected += w.attenuation_db;
                }
            }
            prop_assert_eq!(plan.attenuation_db(a, b), expected);
        }

        #[test]
        fn a_wall_free_path_costs_nothing(walls in prop::collection::vec((pt(), pt(), 0.0..20.0f64), 0..12), y0 in -20.0..20.0f64, y1 in -20.0..20.0f64, x0 in 0.01..10.0f64, x1 in 0.01..10.0f64) {
            // Every wall is at x >= -20; the path stays at x < -20.
            let mut plan = FloorPlan::default();
            for (p0, p1, db) in walls {
                if let Ok(w) = Wall::new(p0, p1, db) {
                    plan.add_wall(w);
                }
            }
            let a = Point2::new(-20.0 - x0, y0);
            let b = Point2::new(-20.0 - x1, y1);
            prop_assert_eq!(plan.attenuation_db(a, b), 0.0);
            prop_assert_eq!(NoObstacles.attenuation_db(a, b), 0.0);
        }
    }
}
