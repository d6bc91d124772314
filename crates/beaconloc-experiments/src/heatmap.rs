//! Heat maps of a radio map (`beaconloc radiomap plot`, the radio-map
//! experiment): per beacon one PNG with three panels side by side, the
//! expected RSSI, its spread and the probability of hearing the beacon,
//! with the walls, the beacons and the surveyed points on top.
//!
//! Bounded: a map of at most [`beaconloc::radiomap::MAX_CELLS`] cells is
//! drawn with at most [`MAX_RECTS`] rectangles per panel (cells merged into
//! blocks on larger maps).

use std::path::{Path, PathBuf};

use beaconloc::radiomap::RssiMap;
use beaconloc::{Beacon, Point2};
use plotters::prelude::*;

use crate::{Error, Result};

/// The most rectangles drawn per panel.
pub const MAX_RECTS: usize = 40_000;

/// What a heat map shows besides the map.
#[derive(Debug, Clone, Copy)]
pub struct Overlay<'a> {
    /// The map's beacons, in its order.
    pub beacons: &'a [Beacon],
    /// Walls as segments, m.
    pub walls: &'a [(Point2, Point2)],
    /// Surveyed points (drawn as dots).
    pub survey: &'a [Point2],
}

/// A colour on a blue-green-yellow ramp for `t` in [0, 1] (viridis-like).
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, (u8, u8, u8)); 5] = [(0.0, (68, 1, 84)), (0.25, (59, 82, 139)), (0.5, (33, 145, 140)), (0.75, (94, 201, 98)), (1.0, (253, 231, 37))];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let i = STOPS.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
    let (a, b) = (STOPS[i - 1], STOPS[i]);
    let f = (t - a.0) / (b.0 - a.0);
    let mix = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * f).round() as u8;
    RGBColor(mix(a.1 .0, b.1 .0), mix(a.1 .1, b.1 .1), mix(a.1 .2, b.1 .2))
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Plot { path: path.to_path_buf(), message: e.to_string() }
}

/// Writes `dir/radiomap-<beacon id>.png` for every beacon of `map`;
/// returns the files. Beacon ids are used as written, with characters
/// other than letters, digits, `-` and `_` replaced by `_`.
pub fn write_heatmaps(map: &RssiMap, overlay: &Overlay<'_>, dir: &Path) -> Result<Vec<PathBuf>> {
    crate::report::create_dir(dir)?;
    crate::plot::register_font()?;
    let mut files = Vec::new();
    for (b, beacon) in overlay.beacons.iter().enumerate().take(map.n_beacons) {
        let safe: String = beacon.id.0.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
        let path = dir.join(format!("radiomap-{safe}.png"));
        draw_beacon(map, b, overlay, &path)?;
        files.push(path);
    }
    Ok(files)
}

/// The three panels of beacon `b`.
fn draw_beacon(map: &RssiMap, b: usize, overlay: &Overlay<'_>, path: &Path) -> Result<()> {
    let (mean, sd, p) = map.layer(b);
    let (x0, y0) = (map.origin.x - 0.5 * map.resolution_m, map.origin.y - 0.5 * map.resolution_m);
    let (x1, y1) = (x0 + map.width as f64 * map.resolution_m, y0 + map.height as f64 * map.resolution_m);
    let aspect = (y1 - y0) / (x1 - x0).max(1e-9);
    let panel_w = 420u32;
    let panel_h = ((panel_w as f64 * aspect) as u32).clamp(160, 900) + 60;
    let root = BitMapBackend::new(path, (panel_w * 3, panel_h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let areas = root.split_evenly((1, 3));
    let range = |v: &[f32]| {
        let lo = v.iter().copied().fold(f32::INFINITY, f32::min) as f64;
        let hi = v.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
        (lo, if hi > lo { hi } else { lo + 1.0 })
    };
    let id = &overlay.beacons[b].id.0;
    let panels: [(&[f32], (f64, f64), String); 3] = [
        (mean, range(mean), format!("{id}: expected RSSI, dBm ({:.0} to {:.0})", range(mean).0, range(mean).1)),
        (sd, range(sd), format!("{id}: spread, dB ({:.1} to {:.1})", range(sd).0, range(sd).1)),
        (p, (0.0, 1.0), format!("{id}: P(heard), 0 to 1")),
    ];
    // Cells merged into k x k blocks (their mean) when there are too many.
    let mut k = 1;
    while (map.width / k).max(1) * (map.height / k).max(1) > MAX_RECTS {
        k += 1;
    }
    for (area, (values, (lo, hi), title)) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(36)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| plot_err(path, e))?;
        chart.configure_mesh().disable_mesh().x_desc("x, m").y_desc("y, m").draw().map_err(|e| plot_err(path, e))?;
        let mut rects = Vec::new();
        for by in (0..map.height).step_by(k) {
            for bx in (0..map.width).step_by(k) {
                let (mut s, mut n) = (0.0, 0.0);
                for iy in by..(by + k).min(map.height) {
                    for ix in bx..(bx + k).min(map.width) {
                        s += values[iy * map.width + ix] as f64;
                        n += 1.0;
                    }
                }
                let c = ramp((s / n - lo) / (hi - lo));
                let (ax, ay) = (x0 + bx as f64 * map.resolution_m, y0 + by as f64 * map.resolution_m);
                let (bx1, by1) = (x0 + ((bx + k).min(map.width)) as f64 * map.resolution_m, y0 + ((by + k).min(map.height)) as f64 * map.resolution_m);
                rects.push(Rectangle::new([(ax, ay), (bx1, by1)], c.filled()));
            }
        }
        chart.draw_series(rects).map_err(|e| plot_err(path, e))?;
        chart.draw_series(overlay.walls.iter().map(|(a, w)| PathElement::new(vec![(a.x, a.y), (w.x, w.y)], BLACK.stroke_width(2)))).map_err(|e| plot_err(path, e))?;
        chart.draw_series(overlay.survey.iter().take(20_000).map(|q| Circle::new((q.x, q.y), 1, WHITE.mix(0.6).filled()))).map_err(|e| plot_err(path, e))?;
        chart
            .draw_series(overlay.beacons.iter().enumerate().map(|(i, bc)| {
                let style = if i == b { RED.filled() } else { WHITE.filled() };
                EmptyElement::at((bc.position.x, bc.position.y)) + Circle::new((0, 0), 4, style) + Text::new(bc.id.0.clone(), (6, -6), ("sans-serif", 11))
            }))
            .map_err(|e| plot_err(path, e))?;
    }
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_one_png_per_beacon_with_the_gradient() {
        let beacons = vec![Beacon::new("A", 0.0, 0.0), Beacon::new("B/2", 3.0, 0.0)];
        let cells = 8 * 5;
        let mean: Vec<f32> = (0..2 * cells).map(|i| -40.0 - (i % 8) as f32 * 5.0).collect();
        let map = RssiMap::from_grid(Point2::new(0.0, 0.0), 0.5, 8, 5, 2, mean, vec![3.0; 2 * cells], vec![0.7; 2 * cells]).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let files = write_heatmaps(&map, &Overlay { beacons: &beacons, walls: &[], survey: &[] }, dir.path()).unwrap();
        assert_eq!(files.len(), 2);
        assert!(files[1].ends_with("radiomap-B_2.png"));
        let img = image::open(&files[0]).unwrap().to_rgb8();
        // The mean panel's colours change from left (strong) to right (weak).
        let (w, h) = img.dimensions();
        let row = h / 2;
        let left = img.get_pixel(w / 3 / 5, row);
        let right = img.get_pixel(w / 3 * 4 / 5, row);
        assert_ne!(left, right);
    }
}
