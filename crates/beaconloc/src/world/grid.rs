//! Occupancy grids: which parts of the map a robot can be in.
//!
//! A grid of square cells, each free, occupied or unknown, anchored in the
//! map frame by the lower-left corner of cell `(0, 0)` (ROS `map_server`'s
//! `origin`; row 0 is the bottom row, at the smallest y). Used by the
//! particle filter to keep particles out of walls and furniture, and by a
//! likelihood-field laser model through [`OccupancyGrid::distance_field`].
//!
//! Reference: Probabilistic Robotics chapter 9 (occupancy grids) and section
//! 6.4 (likelihood fields, which need the distance to the nearest obstacle);
//! ROS `map_server` map format; Amanatides and Woo, "A Fast Voxel Traversal
//! Algorithm for Ray Tracing", Eurographics 1987 (cell traversal);
//! Felzenszwalb and Huttenlocher, "Distance Transforms of Sampled
//! Functions", Theory of Computing 8, 2012 (exact Euclidean distance
//! transform).
//!
//! ```
//! use beaconloc::world::grid::{Cell, OccupancyGrid};
//! use beaconloc::Point2;
//! // 3 x 1 cells of 1 m, the middle one a wall.
//! let g = OccupancyGrid::new(1.0, Point2::new(0.0, 0.0), 3, 1,
//!     vec![Cell::Free, Cell::Occupied, Cell::Free]).unwrap();
//! assert!(g.is_free(Point2::new(0.5, 0.5)));
//! assert!(!g.is_free(Point2::new(1.5, 0.5)));
//! assert!(!g.segment_is_free(Point2::new(0.5, 0.5), Point2::new(2.5, 0.5)));
//! assert_eq!(g.distance_field().at(Point2::new(2.5, 0.5)), Some(1.0));
//! ```

use crate::error::{finite, positive, Result};
use crate::{Error, Point2};

/// What a cell holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cell {
    /// Known to be empty: a robot can be here.
    Free,
    /// Known to be an obstacle.
    Occupied,
    /// Not observed (outside the mapped area).
    Unknown,
}

/// An occupancy grid in the map frame.
///
/// Requires a finite resolution `> 0`, a finite origin, `width, height >= 1`
/// and exactly `width * height` cells, row-major from the bottom row
/// ([`OccupancyGrid::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    resolution_m: f64,
    origin: Point2,
    width: usize,
    height: usize,
    cells: Vec<Cell>,
}

/// The finest and the coarsest cell a grid may have, m: a millimetre and
/// a hundred metres (nav2 maps are 0.01-0.1 m; at 1e-300 every cell index
/// overflows and every pose lands at the origin).
pub const RESOLUTION_RANGE_M: (f64, f64) = (1e-3, 100.0);

impl OccupancyGrid {
    /// A validated grid (resolution within [`RESOLUTION_RANGE_M`], origin
    /// within [`crate::MAX_COORD_M`]). `cells[cy * width + cx]` is the cell whose lower-left
    /// corner is `origin + (cx, cy) * resolution_m`.
    pub fn new(resolution_m: f64, origin: Point2, width: usize, height: usize, cells: Vec<Cell>) -> Result<Self> {
        positive("resolution_m", resolution_m)?;
        if !(RESOLUTION_RANGE_M.0..=RESOLUTION_RANGE_M.1).contains(&resolution_m) {
            return Err(Error::InvalidParameter {
                name: "resolution_m",
                value: resolution_m.to_string(),
                why: "must be within [0.001, 100] m per cell",
            });
        }
        finite("origin.x", origin.x)?;
        finite("origin.y", origin.y)?;
        if origin.x.abs().max(origin.y.abs()) > crate::MAX_COORD_M {
            return Err(Error::InvalidParameter {
                name: "origin",
                value: format!("({}, {})", origin.x, origin.y),
                why: "must lie within 100000 m of (0, 0)",
            });
        }
        if width == 0 || height == 0 {
            return Err(Error::InvalidParameter {
                name: "width x height",
                value: format!("{width} x {height}"),
                why: "a grid needs at least one cell",
            });
        }
        if width.checked_mul(height) != Some(cells.len()) {
            return Err(Error::InvalidParameter {
                name: "cells",
                value: cells.len().to_string(),
                why: "need exactly width * height cells",
            });
        }
        Ok(Self { resolution_m, origin, width, height, cells })
    }

    /// Cell edge length, m.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// Lower-left corner of cell `(0, 0)` in the map frame, m.
    pub fn origin(&self) -> Point2 {
        self.origin
    }

    /// Cells per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// All cells, row-major from the bottom row.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The cell at column `cx`, row `cy`; `None` outside the grid.
    pub fn cell(&self, cx: i64, cy: i64) -> Option<Cell> {
        if cx < 0 || cy < 0 || cx as u64 >= self.width as u64 || cy as u64 >= self.height as u64 {
            return None;
        }
        Some(self.cells[cy as usize * self.width + cx as usize])
    }

    /// Column and row of the cell holding `p` (cells are half-open,
    /// `[lower, upper)`), possibly outside the grid; `None` for a non-finite
    /// point or one so far away that its index overflows.
    pub fn world_to_cell_unbounded(&self, p: Point2) -> Option<(i64, i64)> {
        let gx = ((p.x - self.origin.x) / self.resolution_m).floor();
        let gy = ((p.y - self.origin.y) / self.resolution_m).floor();
        const LIMIT: f64 = (1u64 << 52) as f64;
        if !(gx.abs() < LIMIT && gy.abs() < LIMIT) {
            return None;
        }
        Some((gx as i64, gy as i64))
    }

    /// Column and row of the cell holding `p`; `None` outside the grid or
    /// for a non-finite point.
    pub fn world_to_cell(&self, p: Point2) -> Option<(usize, usize)> {
        let (cx, cy) = self.world_to_cell_unbounded(p)?;
        self.cell(cx, cy).map(|_| (cx as usize, cy as usize))
    }

    /// Centre of cell `(cx, cy)` in the map frame, m (also for indices
    /// outside the grid).
    pub fn cell_center(&self, cx: i64, cy: i64) -> Point2 {
        Point2::new(
            self.origin.x + (cx as f64 + 0.5) * self.resolution_m,
            self.origin.y + (cy as f64 + 0.5) * self.resolution_m,
        )
    }

    /// The cell holding `p`; `Unknown` outside the grid or for a non-finite point.
    pub fn cell_at(&self, p: Point2) -> Cell {
        self.world_to_cell_unbounded(p).and_then(|(cx, cy)| self.cell(cx, cy)).unwrap_or(Cell::Unknown)
    }

    /// True when `p` lies in a free cell (false outside the grid).
    pub fn is_free(&self, p: Point2) -> bool {
        self.cell_at(p) == Cell::Free
    }

    /// Visits every cell the segment `a -> b` touches, in order from `a`'s
    /// cell, until `visit` returns false; returns false if it was stopped.
    ///
    /// Cells are walked with Amanatides and Woo's traversal. When the
    /// segment passes exactly through a cell corner, both cells beside the
    /// corner are visited, so a move cannot slip diagonally between two
    /// obstacles that touch at a corner. Non-finite ends visit nothing and
    /// return false.
    pub fn visit_segment(&self, a: Point2, b: Point2, mut visit: impl FnMut(i64, i64) -> bool) -> bool {
        let (Some((mut cx, mut cy)), Some((bx, by))) = (self.world_to_cell_unbounded(a), self.world_to_cell_unbounded(b))
        else {
            return false;
        };
        if !visit(cx, cy) {
            return false;
        }
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let step_x: i64 = if dx > 0.0 { 1 } else { -1 };
        let step_y: i64 = if dy > 0.0 { 1 } else { -1 };
        // Parametric distance along the segment (0..1) to the next vertical
        // and horizontal cell boundary, and between boundaries.
        let boundary = |c: i64, step: i64, origin: f64| origin + (c + i64::from(step > 0)) as f64 * self.resolution_m;
        let (mut t_max_x, t_delta_x) = if dx != 0.0 {
            ((boundary(cx, step_x, self.origin.x) - a.x) / dx, self.resolution_m / dx.abs())
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        let (mut t_max_y, t_delta_y) = if dy != 0.0 {
            ((boundary(cy, step_y, self.origin.y) - a.y) / dy, self.resolution_m / dy.abs())
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        // Never more steps than the cells between the two ends: guards
        // against rounding that would walk past b.
        let mut remaining = (bx - cx).unsigned_abs() + (by - cy).unsigned_abs();
        while remaining > 0 && (cx, cy) != (bx, by) {
            if t_max_x < t_max_y {
                cx += step_x;
                t_max_x += t_delta_x;
                remaining -= 1;
            } else if t_max_y < t_max_x {
                cy += step_y;
                t_max_y += t_delta_y;
                remaining -= 1;
            } else {
                // Through a corner: touch both side cells, then go diagonal.
                if !visit(cx + step_x, cy) || !visit(cx, cy + step_y) {
                    return false;
                }
                cx += step_x;
                cy += step_y;
                t_max_x += t_delta_x;
                t_max_y += t_delta_y;
                remaining = remaining.saturating_sub(2);
            }
            if !visit(cx, cy) {
                return false;
            }
        }
        true
    }

    /// True when every cell the segment `a -> b` touches is free: a robot
    /// can move straight from `a` to `b` (see [`OccupancyGrid::visit_segment`]).
    pub fn segment_is_free(&self, a: Point2, b: Point2) -> bool {
        self.visit_segment(a, b, |cx, cy| self.cell(cx, cy) == Some(Cell::Free))
    }

    /// True when the segment `a -> b` touches an occupied cell (unknown
    /// cells and the outside of the grid do not count).
    pub fn segment_crosses_occupied(&self, a: Point2, b: Point2) -> bool {
        if !(a.is_finite() && b.is_finite()) {
            return false;
        }
        // Only the part inside the grid can touch an occupied cell; clipping
        // first keeps a segment from far outside from walking millions of
        // empty cells.
        let Some((a, b)) = self.clip(a, b) else { return false };
        !self.visit_segment(a, b, |cx, cy| self.cell(cx, cy) != Some(Cell::Occupied))
    }

    /// The part of `a -> b` inside the grid's rectangle (Liang-Barsky), or
    /// `None` when the segment misses it.
    fn clip(&self, a: Point2, b: Point2) -> Option<(Point2, Point2)> {
        let (x0, y0) = (self.origin.x, self.origin.y);
        let (x1, y1) = (x0 + self.width as f64 * self.resolution_m, y0 + self.height as f64 * self.resolution_m);
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let (t0, t1) = super::geometry::clip_to_box(a, b, Point2::new(x0, y0), Point2::new(x1, y1))?;
        Some((Point2::new(a.x + t0 * dx, a.y + t0 * dy), Point2::new(a.x + t1 * dx, a.y + t1 * dy)))
    }

    /// Distance from `from` along the direction `angle_rad` to the first
    /// occupied cell, capped at `max_range_m`: the range a perfect laser at
    /// `from` would measure (`max_range_m` when nothing is hit, "no return").
    ///
    /// Requires nothing: a non-finite `from` or angle gives `max_range_m`;
    /// a NaN or negative `max_range_m` gives 0. The distance is the exact
    /// one to where the ray enters the occupied cell (0 when `from` is in
    /// one). Unknown cells and the outside of the grid do not stop the ray,
    /// as in [`OccupancyGrid::distance_field`] (nav2_amcl's `map_calc_range`
    /// also stops at unknown cells and at the map edge, and measures between
    /// cell centres). A ray through the exact corner shared by two cells
    /// is stopped if either of them is occupied.
    ///
    /// Reference: Amanatides and Woo 1987 (the traversal of
    /// [`OccupancyGrid::visit_segment`], in metres along the ray);
    /// Probabilistic Robotics section 6.3 (the beam model's expected range
    /// `z*` by ray casting); nav2_amcl `map_range.c`.
    pub fn cast_ray(&self, from: Point2, angle_rad: f64, max_range_m: f64) -> f64 {
        // NaN or negative: no range at all.
        if max_range_m.is_nan() || max_range_m < 0.0 {
            return 0.0;
        }
        if !(from.is_finite() && angle_rad.is_finite()) {
            return max_range_m;
        }
        let (dy, dx) = angle_rad.sin_cos();
        let r = self.resolution_m;
        let (x0, y0) = (self.origin.x, self.origin.y);
        let (w, h) = (self.width as i64, self.height as i64);
        let (x1, y1) = (x0 + self.width as f64 * r, y0 + self.height as f64 * r);
        // Slab clipping of the ray to the grid's rectangle: t in metres.
        let (mut t0, mut t1) = (0.0f64, max_range_m);
        for (p, lo, hi, d) in [(from.x, x0, x1, dx), (from.y, y0, y1, dy)] {
            if d == 0.0 {
                if p < lo || p >= hi {
                    return max_range_m;
                }
            } else {
                let (a, b) = ((lo - p) / d, (hi - p) / d);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
        }
        if t0 > t1 || t0 >= max_range_m {
            return max_range_m;
        }
        let (px, py) = (from.x + t0 * dx, from.y + t0 * dy);
        // Clamped: an entry point on the far edge of the rectangle rounds
        // to the cell just outside.
        let mut cx = (((px - x0) / r).floor() as i64).clamp(0, w - 1);
        let mut cy = (((py - y0) / r).floor() as i64).clamp(0, h - 1);
        let step_x: i64 = if dx > 0.0 { 1 } else { -1 };
        let step_y: i64 = if dy > 0.0 { 1 } else { -1 };
        let boundary = |c: i64, step: i64, origin: f64| origin + (c + i64::from(step > 0)) as f64 * r;
        let (mut t_max_x, t_delta_x) = if dx != 0.0 {
            ((boundary(cx, step_x, x0) - from.x) / dx, r / dx.abs())
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        let (mut t_max_y, t_delta_y) = if dy != 0.0 {
            ((boundary(cy, step_y, y0) - from.y) / dy, r / dy.abs())
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        let occupied = |cx: i64, cy: i64| self.cell(cx, cy) == Some(Cell::Occupied);
        let mut t_entry = t0;
        loop {
            if t_entry >= max_range_m {
                return max_range_m;
            }
            if occupied(cx, cy) {
                return t_entry.max(0.0);
            }
            if t_max_x < t_max_y {
                t_entry = t_max_x;
                cx += step_x;
                t_max_x += t_delta_x;
            } else if t_max_y < t_max_x {
                t_entry = t_max_y;
                cy += step_y;
                t_max_y += t_delta_y;
            } else {
                t_entry = t_max_x;
                if t_entry >= max_range_m {
                    return max_range_m;
                }
                if occupied(cx + step_x, cy) || occupied(cx, cy + step_y) {
                    return t_entry.max(0.0);
                }
                cx += step_x;
                cy += step_y;
                t_max_x += t_delta_x;
                t_max_y += t_delta_y;
            }
            if cx < 0 || cy < 0 || cx >= w || cy >= h {
                return max_range_m;
            }
        }
    }

    /// Indices `(cx, cy)` of the free cells, row by row from the bottom.
    pub fn free_cells(&self) -> Vec<(usize, usize)> {
        (0..self.height)
            .flat_map(|cy| (0..self.width).map(move |cx| (cx, cy)))
            .filter(|&(cx, cy)| self.cells[cy * self.width + cx] == Cell::Free)
            .collect()
    }

    /// Euclidean distance from each cell centre to the centre of the
    /// nearest occupied cell, exact (unknown cells are not obstacles).
    ///
    /// Reference: Felzenszwalb and Huttenlocher 2012, the 1-D lower
    /// envelope of parabolas applied to columns, then rows; O(width x height).
    pub fn distance_field(&self) -> DistanceField {
        let (w, h) = (self.width, self.height);
        let inf = f64::INFINITY;
        let mut f: Vec<f64> = self.cells.iter().map(|c| if *c == Cell::Occupied { 0.0 } else { inf }).collect();
        let mut line_in = vec![0.0; w.max(h)];
        let mut line_out = vec![0.0; w.max(h)];
        let mut scratch = Envelope::new(w.max(h));
        for cx in 0..w {
            for cy in 0..h {
                line_in[cy] = f[cy * w + cx];
            }
            scratch.transform(&line_in[..h], &mut line_out[..h]);
            for cy in 0..h {
                f[cy * w + cx] = line_out[cy];
            }
        }
        for cy in 0..h {
            line_in[..w].copy_from_slice(&f[cy * w..(cy + 1) * w]);
            scratch.transform(&line_in[..w], &mut line_out[..w]);
            f[cy * w..(cy + 1) * w].copy_from_slice(&line_out[..w]);
        }
        let r = self.resolution_m;
        DistanceField {
            resolution_m: r,
            origin: self.origin,
            width: w,
            height: h,
            distance_m: f.into_iter().map(|d2| d2.sqrt() * r).collect(),
        }
    }
}

/// Buffers of the 1-D squared distance transform.
struct Envelope {
    /// Positions of the parabolas in the lower envelope.
    v: Vec<usize>,
    /// Boundaries between them.
    z: Vec<f64>,
}

impl Envelope {
    fn new(n: usize) -> Self {
        Self { v: vec![0; n], z: vec![0.0; n + 1] }
    }

    /// `out[q] = min_p (q - p)^2 + f[p]`, with `f[p] = inf` for no sample.
    fn transform(&mut self, f: &[f64], out: &mut [f64]) {
        let n = f.len();
        // Only finite samples take part; with none, everything stays infinite.
        let mut k: usize = 0;
        let mut any = false;
        for q in 0..n {
            if !f[q].is_finite() {
                continue;
            }
            if !any {
                self.v[0] = q;
                self.z[0] = f64::NEG_INFINITY;
                self.z[1] = f64::INFINITY;
                any = true;
                continue;
            }
            loop {
                let p = self.v[k];
                let s = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
                if s <= self.z[k] && k > 0 {
                    k -= 1;
                    continue;
                }
                if s <= self.z[k] {
                    // k == 0 and the new parabola dominates everywhere.
                    self.v[0] = q;
                    self.z[0] = f64::NEG_INFINITY;
                    self.z[1] = f64::INFINITY;
                } else {
                    k += 1;
                    self.v[k] = q;
                    self.z[k] = s;
                    self.z[k + 1] = f64::INFINITY;
                }
                break;
            }
        }
        if !any {
            out.iter_mut().for_each(|o| *o = f64::INFINITY);
            return;
        }
        let mut j = 0;
        for (q, o) in out.iter_mut().enumerate() {
            while self.z[j + 1] < q as f64 {
                j += 1;
            }
            let p = self.v[j];
            let d = q as f64 - p as f64;
            *o = d * d + f[p];
        }
    }
}

/// Distance to the nearest occupied cell, per cell, m (infinite when the
/// grid has no occupied cell). From [`OccupancyGrid::distance_field`].
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    resolution_m: f64,
    origin: Point2,
    width: usize,
    height: usize,
    distance_m: Vec<f64>,
}

impl DistanceField {
    /// Distance at cell `(cx, cy)`, m; `None` outside the grid.
    pub fn cell(&self, cx: i64, cy: i64) -> Option<f64> {
        if cx < 0 || cy < 0 || cx as u64 >= self.width as u64 || cy as u64 >= self.height as u64 {
            return None;
        }
        Some(self.distance_m[cy as usize * self.width + cx as usize])
    }

    /// Distance at the cell holding `p`, m; `None` outside the grid.
    pub fn at(&self, p: Point2) -> Option<f64> {
        let gx = ((p.x - self.origin.x) / self.resolution_m).floor();
        let gy = ((p.y - self.origin.y) / self.resolution_m).floor();
        if !(gx.is_finite() && gy.is_finite()) || gx < 0.0 || gy < 0.0 {
            return None;
        }
        self.cell(gx as i64, gy as i64)
    }

    /// All distances, row-major from the bottom row, m.
    pub fn values(&self) -> &[f64] {
        &self.distance_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows_top_first: &[&str], res: f64) -> OccupancyGrid {
        let h = rows_top_first.len();
        let w = rows_top_first[0].len();
        let mut cells = Vec::new();
        for row in rows_top_first.iter().rev() {
            for c in row.chars() {
                cells.push(match c {
                    '#' => Cell::Occupied,
                    '?' => Cell::Unknown,
                    _ => Cell::Free,
                });
            }
        }
        OccupancyGrid::new(res, Point2::new(0.0, 0.0), w, h, cells).unwrap()
    }

    #[test]
    fn rejects_bad_shapes() {
        let o = Point2::new(0.0, 0.0);
        assert!(OccupancyGrid::new(0.0, o, 1, 1, vec![Cell::Free]).is_err());
        assert!(OccupancyGrid::new(f64::NAN, o, 1, 1, vec![Cell::Free]).is_err());
        assert!(OccupancyGrid::new(1.0, Point2::new(f64::INFINITY, 0.0), 1, 1, vec![Cell::Free]).is_err());
        assert!(OccupancyGrid::new(1.0, o, 0, 1, vec![]).is_err());
        assert!(OccupancyGrid::new(1.0, o, 2, 1, vec![Cell::Free]).is_err());
    }

    #[test]
    fn row_zero_is_the_bottom() {
        let g = grid(&["#.", ".."], 1.0);
        assert_eq!(g.cell(0, 1), Some(Cell::Occupied));
        assert!(!g.is_free(Point2::new(0.5, 1.5)));
        assert!(g.is_free(Point2::new(0.5, 0.5)));
        assert!(!g.is_free(Point2::new(-0.1, 0.5)));
        assert!(!g.is_free(Point2::new(f64::NAN, 0.5)));
    }

    #[test]
    fn horizontal_move_through_a_wall_is_blocked() {
        let g = grid(&["..#..", "..#..", "..#.."], 0.5);
        assert!(!g.segment_is_free(Point2::new(0.25, 0.7), Point2::new(2.2, 0.7)));
        assert!(g.segment_crosses_occupied(Point2::new(0.25, 0.7), Point2::new(2.2, 0.7)));
        // Stops just before the wall (which starts at x = 1.0).
        assert!(g.segment_is_free(Point2::new(0.25, 0.7), Point2::new(0.99, 0.2)));
        // Both ends beyond the wall, on the same side.
        assert!(g.segment_is_free(Point2::new(1.6, 0.1), Point2::new(2.4, 1.4)));
    }

    #[test]
    fn corner_touching_obstacles_block_the_diagonal() {
        // Occupied at (1,0) and (0,1); the diagonal from (0,0) to (1,1)
        // passes exactly through the shared corner (1, 1) m.
        let g = grid(&["#.", ".#"], 1.0);
        assert_eq!(g.cell(1, 0), Some(Cell::Occupied));
        assert_eq!(g.cell(0, 1), Some(Cell::Occupied));
        assert!(!g.segment_is_free(Point2::new(0.5, 0.5), Point2::new(1.5, 1.5)));
        // A diagonal that misses the corner but clips cell (1, 0).
        assert!(!g.segment_is_free(Point2::new(0.5, 0.3), Point2::new(1.5, 1.2)));
    }

    #[test]
    fn segment_within_one_cell_and_outside() {
        let g = grid(&["...", "...", "..."], 1.0);
        assert!(g.segment_is_free(Point2::new(1.1, 1.1), Point2::new(1.9, 1.8)));
        assert!(!g.segment_is_free(Point2::new(1.1, 1.1), Point2::new(3.5, 1.5)));
        assert!(!g.segment_crosses_occupied(Point2::new(1.1, 1.1), Point2::new(3.5, 1.5)));
        assert!(!g.segment_is_free(Point2::new(f64::NAN, 1.1), Point2::new(1.5, 1.5)));
    }

    #[test]
    fn visits_cells_in_order_without_gaps() {
        let g = grid(&["....", "....", "...."], 1.0);
        let mut seen = Vec::new();
        g.visit_segment(Point2::new(0.5, 0.2), Point2::new(3.5, 2.7), |x, y| {
            seen.push((x, y));
            true
        });
        assert_eq!(seen.first(), Some(&(0, 0)));
        assert_eq!(seen.last(), Some(&(3, 2)));
        for w in seen.windows(2) {
            let d = (w[1].0 - w[0].0).abs() + (w[1].1 - w[0].1).abs();
            assert_eq!(d, 1, "{seen:?}");
        }
    }

    #[test]
    fn far_away_segments_end_quickly() {
        let g = grid(&["...", ".#.", "..."], 1.0);
        assert!(!g.segment_crosses_occupied(Point2::new(-1e12, 0.5), Point2::new(1e12, 0.7)));
        assert!(g.segment_crosses_occupied(Point2::new(-1e12, 1.5), Point2::new(1e12, 1.5)));
        assert!(!g.segment_is_free(Point2::new(0.5, 0.5), Point2::new(1e12, 0.5)));
        assert!(!g.segment_crosses_occupied(Point2::new(5.0, 5.0), Point2::new(9.0, 9.0)));
    }

    #[test]
    fn cast_ray_hits_walls_exactly() {
        // A wall column at x in [2, 2.5) (cells of 0.5 m).
        let g = grid(&["....#...", "....#...", "....#..."], 0.5);
        assert!((g.cast_ray(Point2::new(0.3, 0.7), 0.0, 10.0) - 1.7).abs() < 1e-12);
        // Leaving the grid on the left: no return.
        assert_eq!(g.cast_ray(Point2::new(0.3, 0.7), std::f64::consts::PI, 10.0), 10.0);
        // Capped by the maximum range.
        assert_eq!(g.cast_ray(Point2::new(0.3, 0.7), 0.0, 1.0), 1.0);
        // Diagonal: enters the wall column at x = 2, so at distance 1.7 / cos(a).
        let a = 0.3f64;
        let d = g.cast_ray(Point2::new(0.3, 0.2), a, 10.0);
        assert!((d - 1.7 / a.cos()).abs() < 1e-9, "{d}");
        // From behind the wall going left it meets the wall's right face at 2.5.
        assert!((g.cast_ray(Point2::new(3.9, 1.2), std::f64::consts::PI, 10.0) - 1.4).abs() < 1e-9);
        // Inside an occupied cell: 0.
        assert_eq!(g.cast_ray(Point2::new(2.2, 1.2), 1.0, 10.0), 0.0);
        // Non-finite input, bad range.
        assert_eq!(g.cast_ray(Point2::new(f64::NAN, 1.2), 1.0, 3.0), 3.0);
        assert_eq!(g.cast_ray(Point2::new(0.3, 1.2), f64::INFINITY, 3.0), 3.0);
        assert_eq!(g.cast_ray(Point2::new(0.3, 1.2), 0.0, f64::NAN), 0.0);
        assert_eq!(g.cast_ray(Point2::new(0.3, 1.2), 0.0, -1.0), 0.0);
    }

    #[test]
    fn cast_ray_from_outside_the_grid() {
        let g = grid(&["....#...", "....#...", "....#..."], 0.5);
        // From x = -1 towards +x: enters the grid at 0, hits the wall at 2.
        assert!((g.cast_ray(Point2::new(-1.0, 0.7), 0.0, 10.0) - 3.0).abs() < 1e-12);
        // From the right, outside: meets the wall's right face at 2.5.
        assert!((g.cast_ray(Point2::new(6.0, 0.7), std::f64::consts::PI, 10.0) - 3.5).abs() < 1e-12);
        // Missing the grid entirely.
        assert_eq!(g.cast_ray(Point2::new(-1.0, 5.0), 0.0, 10.0), 10.0);
        // Infinite maximum range: a miss is infinite, a hit finite.
        assert_eq!(g.cast_ray(Point2::new(0.3, 0.7), std::f64::consts::PI, f64::INFINITY), f64::INFINITY);
        assert!((g.cast_ray(Point2::new(0.3, 0.7), 0.0, f64::INFINITY) - 1.7).abs() < 1e-12);
    }

    #[test]
    fn cast_ray_through_a_corner_between_touching_obstacles() {
        // Occupied at (1,0) and (0,1); the diagonal from the centre of (0,0)
        // passes exactly through their shared corner (1, 1).
        let g = grid(&["#.", ".#"], 1.0);
        let d = g.cast_ray(Point2::new(0.5, 0.5), std::f64::consts::FRAC_PI_4, 10.0);
        assert!((d - 0.5 * 2f64.sqrt()).abs() < 1e-9, "{d}");
    }

    #[test]
    fn distance_field_small_case() {
        let g = grid(&["#...", "....", "...."], 1.0);
        let d = g.distance_field();
        assert_eq!(d.cell(0, 2), Some(0.0));
        assert_eq!(d.cell(3, 2), Some(3.0));
        assert!((d.cell(3, 0).unwrap() - 13f64.sqrt()).abs() < 1e-12);
        let empty = grid(&["..", ".."], 1.0);
        assert_eq!(empty.distance_field().cell(0, 0), Some(f64::INFINITY));
    }
}
