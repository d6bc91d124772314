//! Properties of occupancy grids (`beaconloc::world::grid`): world <-> cell
//! round trips, segment traversal against dense sampling, and the exact
//! distance transform against brute force.

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::Point2;
use proptest::prelude::*;

fn arb_grid() -> impl Strategy<Value = OccupancyGrid> {
    (1usize..12, 1usize..12, 0.05..2.0f64, -50.0..50.0f64, -50.0..50.0f64).prop_flat_map(|(w, h, r, ox, oy)| {
        prop::collection::vec(prop_oneof![4 => Just(Cell::Free), 2 => Just(Cell::Occupied), 1 => Just(Cell::Unknown)], w * h)
            .prop_map(move |cells| OccupancyGrid::new(r, Point2::new(ox, oy), w, h, cells).unwrap())
    })
}

proptest! {
    #[test]
    fn cell_centre_round_trips(g in arb_grid(), fx in 0.0..1.0f64, fy in 0.0..1.0f64) {
        let cx = ((g.width() as f64 * fx) as usize).min(g.width() - 1);
        let cy = ((g.height() as f64 * fy) as usize).min(g.height() - 1);
        let c = g.cell_center(cx as i64, cy as i64);
        prop_assert_eq!(g.world_to_cell(c), Some((cx, cy)));
    }

    #[test]
    fn points_land_in_the_cell_that_contains_them(g in arb_grid(), px in -60.0..80.0f64, py in -60.0..80.0f64) {
        let p = Point2::new(px, py);
        match g.world_to_cell(p) {
            Some((cx, cy)) => {
                let c = g.cell_center(cx as i64, cy as i64);
                let half = g.resolution_m() / 2.0 + 1e-9;
                prop_assert!((p.x - c.x).abs() <= half && (p.y - c.y).abs() <= half);
                prop_assert_eq!(g.is_free(p), g.cells()[cy * g.width() + cx] == Cell::Free);
            }
            None => {
                let o = g.origin();
                let (w, h) = (g.width() as f64 * g.resolution_m(), g.height() as f64 * g.resolution_m());
                let inside = p.x >= o.x + 1e-9 && p.y >= o.y + 1e-9 && p.x < o.x + w - 1e-9 && p.y < o.y + h - 1e-9;
                prop_assert!(!inside, "{p:?} is inside but got no cell");
                prop_assert!(!g.is_free(p));
            }
        }
    }

    /// Every point on the segment lies in a visited cell (dense sampling),
    /// so a free segment never passes through a non-free cell.
    #[test]
    fn traversal_covers_the_segment(g in arb_grid(), a in (-0.5..1.5f64, -0.5..1.5f64), b in (-0.5..1.5f64, -0.5..1.5f64)) {
        let o = g.origin();
        let (w, h) = (g.width() as f64 * g.resolution_m(), g.height() as f64 * g.resolution_m());
        let pa = Point2::new(o.x + a.0 * w, o.y + a.1 * h);
        let pb = Point2::new(o.x + b.0 * w, o.y + b.1 * h);
        let mut seen = std::collections::HashSet::new();
        g.visit_segment(pa, pb, |x, y| { seen.insert((x, y)); true });
        for k in 0..=400 {
            let u = k as f64 / 400.0;
            let p = Point2::new(pa.x + u * (pb.x - pa.x), pa.y + u * (pb.y - pa.y));
            let c = g.world_to_cell_unbounded(p).unwrap();
            prop_assert!(seen.contains(&c), "sample {p:?} in {c:?} not visited");
            if g.segment_is_free(pa, pb) {
                prop_assert!(g.is_free(p));
            }
        }
        let crosses = seen.iter().any(|&(x, y)| g.cell(x, y) == Some(Cell::Occupied));
        prop_assert_eq!(g.segment_crosses_occupied(pa, pb), crosses);
    }

    #[test]
    fn distance_transform_matches_brute_force(g in arb_grid()) {
        let d = g.distance_field();
        let occupied: Vec<(usize, usize)> = (0..g.height())
            .flat_map(|cy| (0..g.width()).map(move |cx| (cx, cy)))
            .filter(|&(cx, cy)| g.cells()[cy * g.width() + cx] == Cell::Occupied)
            .collect();
        for cy in 0..g.height() {
            for cx in 0..g.width() {
                let brute = occupied
                    .iter()
                    .map(|&(ox, oy)| {
                        let (dx, dy) = (cx as f64 - ox as f64, cy as f64 - oy as f64);
                        (dx * dx + dy * dy).sqrt() * g.resolution_m()
                    })
                    .fold(f64::INFINITY, f64::min);
                let got = d.cell(cx as i64, cy as i64).unwrap();
                if brute.is_infinite() {
                    prop_assert!(got.is_infinite());
                } else {
                    prop_assert!((got - brute).abs() <= 1e-9 * (1.0 + brute), "({cx},{cy}): {got} vs {brute}");
                }
            }
        }
    }
}
