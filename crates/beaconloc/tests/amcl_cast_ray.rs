//! `OccupancyGrid::cast_ray` against the grid's own cell traversal
//! (`segment_crosses_occupied`, Amanatides-Woo): the ray is clear up to the
//! returned range and enters an occupied cell right after it.

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::Point2;
use proptest::prelude::*;

fn random_grid(w: usize, h: usize, res: f64, bits: &[bool]) -> OccupancyGrid {
    let cells = (0..w * h).map(|i| if bits[i % bits.len()] { Cell::Occupied } else { Cell::Free }).collect();
    OccupancyGrid::new(res, Point2::new(-1.0, 0.5), w, h, cells).unwrap()
}

proptest! {
    #[test]
    fn cast_ray_agrees_with_the_traversal(
        w in 1usize..30, h in 1usize..30, res in 0.05f64..1.0,
        bits in prop::collection::vec(prop::bool::weighted(0.15), 1..200),
        fx in -0.2f64..1.2, fy in -0.2f64..1.2, angle in -4.0f64..4.0, max in 0.0f64..40.0,
    ) {
        let g = random_grid(w, h, res, &bits);
        let from = Point2::new(-1.0 + fx * w as f64 * res, 0.5 + fy * h as f64 * res);
        let d = g.cast_ray(from, angle, max);
        prop_assert!((0.0..=max).contains(&d), "{d} of {max}");
        let at = |t: f64| Point2::new(from.x + t * angle.cos(), from.y + t * angle.sin());
        let eps = 1e-7 * (1.0 + max);
        if d > eps {
            prop_assert!(!g.segment_crosses_occupied(from, at(d - eps)), "blocked before {d}");
        }
        if d < max {
            // Just past the range the ray is in (or, at a corner, beside) an occupied cell.
            let p = at(d + eps);
            prop_assert!(g.segment_crosses_occupied(from, p), "nothing hit at {d}");
        }
    }
}
