//! A track plot of any scenario and its estimated poses (`beaconloc plot`).
//!
//! One figure: on top the map (occupied cells of an occupancy grid), the
//! walls, the beacons with their ids, the ground-truth track and each
//! method's track in its own colour; below it each method's position error
//! over time against the ground truth interpolated at the estimate's time
//! ([`beaconloc::pipeline::metrics::truth_at`], as `beaconloc locate` scores). A
//! scenario without ground truth gets the map panel only, and its title
//! says so.
//!
//! The work is bounded whatever the input's size, so a poses file of
//! millions of rows gives a figure of a few hundred kilobytes:
//! - every series (a track, the truth, an error curve) is decimated to at
//!   most [`MAX_POINTS_PER_SERIES`] points: every k-th point, the first
//!   and the last kept (the error statistics in the legend use all points);
//! - the occupied cells are merged into horizontal runs, and the grid is
//!   coarsened by 2, 4, 8 ... (a block is occupied when any of its cells
//!   is) until at most [`MAX_MAP_RECTS`] runs remain;
//! - the map panel shows the world (map, walls, beacons, truth, plus a
//!   margin); tracks are clipped at its edge, and the estimates outside it
//!   are counted in the title instead of stretching the axes.

use std::collections::BTreeMap;
use std::path::Path;

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::pipeline::metrics::{self, ErrorStats};
use beaconloc::world::geometry::clip_to_box;
use beaconloc::{Point2, PoseEstimate, Scenario};
use plotters::style::RGBColor;

use crate::plot::{self, colors, Chart, Legend, PlotArea, Series, Style};
use crate::Result;

/// The most points drawn per series; longer series are decimated.
pub const MAX_POINTS_PER_SERIES: usize = 4000;

/// The most rectangles drawn for the map's occupied cells.
pub const MAX_MAP_RECTS: usize = 20_000;

/// What a track plot shows. Pure data: read the files with `beaconloc-io`.
#[derive(Debug, Clone, Copy)]
pub struct TrackPlot<'a> {
    /// The scenario: its beacons and ground truth (`truth` may be empty).
    pub scenario: &'a Scenario,
    /// An occupancy grid to draw under the tracks (its occupied cells).
    pub map: Option<&'a OccupancyGrid>,
    /// Walls as segments `(x1, y1, x2, y2)`, m.
    pub walls: &'a [(f64, f64, f64, f64)],
    /// The estimates, of one method or several: grouped by
    /// [`PoseEstimate::method`] in order of first appearance, each group
    /// drawn in time order. Estimates with a non-finite time or position
    /// are left out.
    pub poses: &'a [PoseEstimate],
}

/// One method's track as drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodTrack {
    /// The method label.
    pub label: String,
    /// Its estimates with a finite time and position.
    pub poses: usize,
    /// The points of its track drawn after decimation.
    pub drawn: usize,
    /// Its error against the interpolated truth (`None`: no truth, or no
    /// estimate within the truth's time span).
    pub error: Option<ErrorStats>,
}

/// What [`write_track_plot`] drew.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackSummary {
    /// Per method, in legend order.
    pub methods: Vec<MethodTrack>,
    /// Estimates outside the map panel (left off it).
    pub off_plot: usize,
    /// Whether the error panel was drawn (the scenario has ground truth).
    pub error_panel: bool,
    /// Where the map panel's plotting area is in the image.
    pub map_area: PlotArea,
}

/// The figure's width, px.
const WIDTH_PX: u32 = 1200;
/// Fonts and margins, relative to the experiment figures' defaults.
const SCALE: f64 = 1.0;
/// The error panel's height, px.
const ERROR_PANEL_PX: u32 = 420;
/// Method colours; red is the beacons', black the truth's, grey the map's.
const METHOD_COLORS: [RGBColor; 8] =
    [colors::BLUE, colors::ORANGE, colors::GREEN, colors::PURPLE, colors::BROWN, colors::CYAN, colors::OLIVE, colors::PINK];

/// A rectangle of the plane: `(x0, x1, y0, y1)`, m.
type Bounds = (f64, f64, f64, f64);

/// Draws the track plot of `plot` to `path`, a PNG or an SVG by its
/// extension; see the [module docs](self) for the panels and the bounds
/// on the work.
///
/// Requires the scenario's truth sorted by time (as `beaconloc-io` reads
/// it). Errors: [`crate::Error::Plot`] naming `path` for an extension other
/// than `.png` or `.svg`, or when drawing fails; [`crate::Error::Io`] when
/// the file cannot be written.
///
/// ```no_run
/// use beaconloc_experiments::track::{write_track_plot, TrackPlot};
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let (scenario, _) = beaconloc_io::read_scenario("scenario".as_ref())?;
/// let poses = beaconloc_io::read_poses("poses.csv".as_ref())?;
/// let map = beaconloc_io::read_scenario_map("scenario".as_ref())?;
/// let plot = TrackPlot { scenario: &scenario, map: map.as_ref(), walls: &[], poses: &poses };
/// let summary = write_track_plot(&plot, "track.svg".as_ref())?;
/// for m in &summary.methods {
///     println!("{}: {} estimates, mean error {:?} m", m.label, m.poses, m.error.map(|e| e.mean_m));
/// }
/// # Ok(()) }
/// ```
pub fn write_track_plot(plot: &TrackPlot, path: &Path) -> Result<TrackSummary> {
    let groups = group_by_method(plot.poses);
    let world = world_bounds(plot).or_else(|| points_bounds(groups.iter().flat_map(|g| g.1.iter().map(|p| (p.x_m, p.y_m)))));
    let view = padded(world.unwrap_or((0.0, 1.0, 0.0, 1.0)));
    let has_truth = !plot.scenario.truth.is_empty();
    let t0 = time_origin(plot, &groups);

    let mut methods = Vec::new();
    let mut tracks = Vec::new();
    let mut errors = Vec::new();
    let mut off_plot = 0;
    for (i, (label, poses)) in groups.iter().enumerate() {
        let color = METHOD_COLORS[i % METHOD_COLORS.len()];
        let pts: Vec<(f64, f64)> = poses.iter().map(|p| (p.x_m, p.y_m)).collect();
        off_plot += pts.iter().filter(|&&p| !inside(p, view)).count();
        let drawn = decimate(&pts, MAX_POINTS_PER_SERIES);
        tracks.extend(track_series(label, color, &clip_polyline(&drawn, view)));
        let err: Vec<(f64, f64)> = poses
            .iter()
            .filter_map(|p| metrics::truth_at(&plot.scenario.truth, p.t_s).map(|q| (p.t_s - t0, (p.x_m - q.x).hypot(p.y_m - q.y))))
            .collect();
        let error = ErrorStats::from_errors(&err.iter().map(|e| e.1).collect::<Vec<_>>());
        if has_truth {
            let name = match error {
                Some(s) => format!("{label}: mean {:.2} m, p90 {:.2} m", s.mean_m, s.p90_m),
                None => format!("{label}: no estimate within the truth's time span"),
            };
            let curve = decimate(&err, MAX_POINTS_PER_SERIES);
            errors.push(match curve.len() {
                1 => Series::new(name, color, Style::Dots(3, 1.0), curve),
                _ => Series::new(name, color, Style::Segments(2), curve.windows(2).flat_map(|w| [w[0], w[1]]).collect()),
            });
        }
        methods.push(MethodTrack { label: label.clone(), poses: poses.len(), drawn: drawn.len(), error });
    }

    let (map_chart, map_px) = map_chart(plot, view, tracks, off_plot);
    let mut panels = vec![(map_chart, map_px)];
    if has_truth {
        panels.push((error_chart(errors, t0), ERROR_PANEL_PX));
    }
    let placed = plot::save_stacked(path, WIDTH_PX, SCALE, &panels)?;
    Ok(TrackSummary { methods, off_plot, error_panel: has_truth, map_area: placed[0] })
}

/// The poses grouped by method label in order of first appearance, each
/// group sorted by time; non-finite estimates left out.
fn group_by_method(poses: &[PoseEstimate]) -> Vec<(String, Vec<&PoseEstimate>)> {
    let mut order: BTreeMap<&str, usize> = BTreeMap::new();
    let mut groups: Vec<(String, Vec<&PoseEstimate>)> = Vec::new();
    for p in poses.iter().filter(|p| p.t_s.is_finite() && p.x_m.is_finite() && p.y_m.is_finite()) {
        let k = *order.entry(p.method.as_str()).or_insert_with(|| {
            groups.push((p.method.clone(), Vec::new()));
            groups.len() - 1
        });
        groups[k].1.push(p);
    }
    for g in &mut groups {
        g.1.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    }
    groups
}

/// The time axis starts at the first truth sample, or the first estimate.
fn time_origin(plot: &TrackPlot, groups: &[(String, Vec<&PoseEstimate>)]) -> f64 {
    let first_pose = groups.iter().filter_map(|g| g.1.first().map(|p| p.t_s)).fold(f64::INFINITY, f64::min);
    match plot.scenario.truth.first() {
        Some(t) => t.t_s.min(first_pose),
        None if first_pose.is_finite() => first_pose,
        None => 0.0,
    }
}

/// The extent of the map's known cells, the walls, the beacons and the truth.
fn world_bounds(plot: &TrackPlot) -> Option<Bounds> {
    let mut pts: Vec<(f64, f64)> = plot.scenario.beacons.iter().map(|b| (b.position.x, b.position.y)).collect();
    pts.extend(plot.scenario.truth.iter().map(|t| (t.x_m, t.y_m)));
    pts.extend(plot.walls.iter().flat_map(|w| [(w.0, w.1), (w.2, w.3)]));
    if let Some(g) = plot.map {
        if let Some((cx0, cx1, cy0, cy1)) = known_cells(g) {
            let (o, r) = (g.origin(), g.resolution_m());
            pts.push((o.x + cx0 as f64 * r, o.y + cy0 as f64 * r));
            pts.push((o.x + (cx1 + 1) as f64 * r, o.y + (cy1 + 1) as f64 * r));
        }
    }
    points_bounds(pts.into_iter())
}

/// The columns and rows spanned by cells that are not unknown.
fn known_cells(g: &OccupancyGrid) -> Option<(usize, usize, usize, usize)> {
    let mut b: Option<(usize, usize, usize, usize)> = None;
    for (i, c) in g.cells().iter().enumerate() {
        if *c == Cell::Unknown {
            continue;
        }
        let (cx, cy) = (i % g.width(), i / g.width());
        b = Some(match b {
            None => (cx, cx, cy, cy),
            Some((x0, x1, y0, y1)) => (x0.min(cx), x1.max(cx), y0.min(cy), y1.max(cy)),
        });
    }
    b
}

fn points_bounds(pts: impl Iterator<Item = (f64, f64)>) -> Option<Bounds> {
    let mut b: Option<Bounds> = None;
    for (x, y) in pts.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        b = Some(match b {
            None => (x, x, y, y),
            Some((x0, x1, y0, y1)) => (x0.min(x), x1.max(x), y0.min(y), y1.max(y)),
        });
    }
    b
}

/// The bounds plus a margin of 5 % of the larger span, at least 0.5 m.
fn padded((x0, x1, y0, y1): Bounds) -> Bounds {
    let m = (0.05 * (x1 - x0).max(y1 - y0)).max(0.5);
    (x0 - m, x1 + m, y0 - m, y1 + m)
}

fn inside(p: (f64, f64), v: Bounds) -> bool {
    p.0 >= v.0 && p.0 <= v.1 && p.1 >= v.2 && p.1 <= v.3
}

/// At most `max` (>= 2) of `v`: every k-th element, the first and the last.
fn decimate<T: Copy>(v: &[T], max: usize) -> Vec<T> {
    let max = max.max(2);
    if v.len() <= max {
        return v.to_vec();
    }
    let k = (v.len() - 1).div_ceil(max - 1);
    let mut out: Vec<T> = v.iter().step_by(k).copied().collect();
    let last = v.len() - 1;
    if last / k * k != last {
        out.extend(v.last().copied());
    }
    out
}

/// The polyline through `pts` clipped to `view` (Liang-Barsky per
/// segment): the pieces inside, each a polyline.
fn clip_polyline(pts: &[(f64, f64)], view: Bounds) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    if let [only] = pts {
        if inside(*only, view) {
            pieces.push(vec![*only]);
        }
    }
    let mut open = false;
    for w in pts.windows(2) {
        match clip_segment(w[0], w[1], view) {
            Some((a, b)) => {
                match pieces.last_mut() {
                    // The segment goes on from where the last one ended inside.
                    Some(last) if open && a == w[0] => last.push(b),
                    _ => pieces.push(vec![a, b]),
                }
                open = b == w[1];
            }
            None => open = false,
        }
    }
    pieces
}

/// The part of segment `a`-`b` inside `v`, if any.
fn clip_segment(a: (f64, f64), b: (f64, f64), v: Bounds) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (pa, pb) = (Point2::new(a.0, a.1), Point2::new(b.0, b.1));
    let (t0, t1) = clip_to_box(pa, pb, Point2::new(v.0, v.2), Point2::new(v.1, v.3))?;
    let at = |t: f64| if t == 0.0 { a } else if t == 1.0 { b } else { (a.0 + t * dx, a.1 + t * dy) };
    Some((at(t0), at(t1)))
}

/// A method's clipped track as separate segments (a thick polyline's
/// joins spike at sharp turns in the bitmap backend, and fixes turn
/// sharply), plus dots for pieces of a single point.
fn track_series(label: &str, color: RGBColor, pieces: &[Vec<(f64, f64)>]) -> Vec<Series> {
    let segments = pieces.iter().flat_map(|p| p.windows(2).flat_map(|w| [w[0], w[1]])).collect();
    let singles: Vec<(f64, f64)> = pieces.iter().filter(|p| p.len() == 1).map(|p| p[0]).collect();
    let mut series = vec![Series::new(label, color, Style::Segments(2), segments)];
    if !singles.is_empty() {
        series.push(Series::unlabelled(color, Style::Dots(3, 1.0), singles));
    }
    series
}

/// The truth's clipped track, dashed; the first piece carries the legend entry.
fn truth_series(pieces: &[Vec<(f64, f64)>]) -> Vec<Series> {
    pieces
        .iter()
        .enumerate()
        .map(|(i, piece)| {
            let style = if piece.len() == 1 { Style::Dots(3, 1.0) } else { Style::Dashed(2) };
            match i {
                0 => Series::new("truth", colors::BLACK, style, piece.clone()),
                _ => Series::unlabelled(colors::BLACK, style, piece.clone()),
            }
        })
        .collect()
}

/// The occupied cells as rectangles (corner pairs), merged into
/// horizontal runs of blocks of 1, 2, 4 ... cells until at most
/// [`MAX_MAP_RECTS`] remain.
fn occupied_rects(g: &OccupancyGrid) -> Vec<(f64, f64)> {
    let (w, h) = (g.width(), g.height());
    let mut k = 1usize;
    loop {
        let (bw, bh) = (w.div_ceil(k), h.div_ceil(k));
        let mut occupied = vec![false; bw * bh];
        for (i, c) in g.cells().iter().enumerate() {
            if *c == Cell::Occupied {
                occupied[(i / w / k) * bw + (i % w) / k] = true;
            }
        }
        let mut runs = Vec::new();
        for by in 0..bh {
            let row = &occupied[by * bw..(by + 1) * bw];
            let mut bx = 0;
            while bx < bw {
                if !row[bx] {
                    bx += 1;
                    continue;
                }
                let start = bx;
                while bx < bw && row[bx] {
                    bx += 1;
                }
                runs.push((start * k, (bx * k).min(w), by * k, ((by + 1) * k).min(h)));
            }
        }
        if runs.len() <= MAX_MAP_RECTS || k >= w.max(h) {
            let (o, r) = (g.origin(), g.resolution_m());
            return runs
                .into_iter()
                .flat_map(|(x0, x1, y0, y1)| [(o.x + x0 as f64 * r, o.y + y0 as f64 * r), (o.x + x1 as f64 * r, o.y + y1 as f64 * r)])
                .collect();
        }
        k *= 2;
    }
}

/// The map panel and its height, px: the view widened to the panel's
/// aspect so a metre is as long across as up, with a band on top for the
/// legend.
fn map_chart(plot: &TrackPlot, view: Bounds, tracks: Vec<Series>, off_plot: usize) -> (Chart, u32) {
    let mut series = Vec::new();
    if let Some(g) = plot.map {
        let rects = occupied_rects(g);
        if !rects.is_empty() {
            series.push(Series::new("map: occupied cells", colors::GREY, Style::Rects, rects));
        }
    }
    if !plot.walls.is_empty() {
        let segs = plot.walls.iter().flat_map(|w| [(w.0, w.1), (w.2, w.3)]).collect();
        series.push(Series::new("walls", colors::BLACK, Style::Segments(3), segs));
    }
    let truth: Vec<(f64, f64)> = plot.scenario.truth.iter().map(|t| (t.x_m, t.y_m)).collect();
    let truth = clip_polyline(&decimate(&truth, MAX_POINTS_PER_SERIES), view);
    series.extend(truth_series(&truth));
    series.extend(tracks);
    let beacons: Vec<(f64, f64)> = plot.scenario.beacons.iter().map(|b| (b.position.x, b.position.y)).collect();
    if !beacons.is_empty() {
        let ids = plot.scenario.beacons.iter().map(|b| format!("  {}", b.id)).collect();
        series.push(Series::new("beacons", colors::RED, Style::Triangles(10), beacons.clone()));
        series.push(Series::unlabelled(colors::RED, Style::Text(ids, 18), beacons));
    }
    // Pixels around the plotting area (margins, axes, caption), at SCALE 1.
    let (plot_w, frame_h) = (WIDTH_PX as f64 - 2.0 * 12.0 - 72.0, 2.0 * 12.0 + 52.0 + 40.0);
    let legend_px = 20.0 + 22.0 * series.iter().filter(|s| s.label.is_some()).count() as f64;
    let (x0, x1, y0, y1) = view;
    let m_per_px = (x1 - x0) / plot_w;
    let data_h = ((y1 - y0) / m_per_px).clamp(250.0, 1100.0);
    // A clamped height: widen the shorter axis so the aspect still holds.
    let (x_range, y_mid_span) = if (y1 - y0) / m_per_px > data_h {
        let half = 0.5 * (y1 - y0) * plot_w / data_h;
        (((x0 + x1) / 2.0 - half, (x0 + x1) / 2.0 + half), y1 - y0)
    } else {
        ((x0, x1), data_h * m_per_px)
    };
    let m_per_px = (x_range.1 - x_range.0) / plot_w;
    let y_mid = (y0 + y1) / 2.0;
    let y_range = (y_mid - y_mid_span / 2.0, y_mid + y_mid_span / 2.0 + legend_px * m_per_px);
    let height = (data_h + legend_px + frame_h).round() as u32;
    let what = if plot.scenario.truth.is_empty() { "Tracks (no ground truth: no error panel)" } else { "Tracks against the ground truth" };
    let title = if off_plot > 0 { format!("{what} ({off_plot} estimates off the plot)") } else { what.to_string() };
    let chart = Chart { title, x_label: "x [m]".into(), y_label: "y [m]".into(), x_range, y_range, series, legend: Legend::UpperRight };
    (chart, height)
}

/// The error panel: time from `t0` against the position error, y from 0,
/// with room on top for the legend.
fn error_chart(errors: Vec<Series>, t0: f64) -> Chart {
    let n = errors.len();
    let chart = Chart::fitted(
        "Position error against the interpolated ground truth",
        if t0 == 0.0 { "time [s]".to_string() } else { format!("time from t = {t0} s [s]") },
        "position error [m]",
        errors,
        0.02,
    );
    let top = chart.y_range.1.max(0.1) * (1.05 + 0.1 * n as f64);
    Chart { y_range: (0.0, top), ..chart }.with_legend(Legend::UpperRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimate_keeps_first_and_last_and_the_bound() {
        for len in [0usize, 1, 2, 5, 4000, 4001, 4002, 7999, 8000, 123_457, 1_000_000] {
            let v: Vec<usize> = (0..len).collect();
            let d = decimate(&v, MAX_POINTS_PER_SERIES);
            assert!(d.len() <= MAX_POINTS_PER_SERIES, "{len}: {}", d.len());
            assert_eq!(d.first(), v.first());
            assert_eq!(d.last(), v.last());
            if len > MAX_POINTS_PER_SERIES {
                assert!(d.len() > MAX_POINTS_PER_SERIES / 2, "{len}: only {}", d.len());
            } else {
                assert_eq!(d, v);
            }
        }
    }

    #[test]
    fn clipping_splits_a_track_that_leaves_the_view() {
        let view = (0.0, 10.0, 0.0, 10.0);
        let pts = [(1.0, 1.0), (2.0, 2.0), (20.0, 2.0), (3.0, 3.0), (4.0, 4.0)];
        let pieces = clip_polyline(&pts, view);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0], vec![(1.0, 1.0), (2.0, 2.0), (10.0, 2.0)]);
        // Back in where the segment (20, 2)-(3, 3) crosses x = 10.
        let back = pieces[1][0];
        assert!((back.0 - 10.0).abs() < 1e-12 && (back.1 - (2.0 + 10.0 / 17.0)).abs() < 1e-12, "{back:?}");
        assert_eq!(&pieces[1][1..], &[(3.0, 3.0), (4.0, 4.0)]);
        // Wholly outside: nothing.
        assert!(clip_polyline(&[(20.0, 20.0), (30.0, 30.0)], view).is_empty());
        // Crossing the view without a point inside.
        assert_eq!(clip_polyline(&[(-5.0, 5.0), (15.0, 5.0)], view), vec![vec![(0.0, 5.0), (10.0, 5.0)]]);
    }

    #[test]
    fn occupied_cells_merge_into_runs_and_coarsen_to_the_bound() {
        use beaconloc::Point2;
        // One row of 3 occupied cells, a gap, 1 more: two runs.
        let cells = [Cell::Occupied, Cell::Occupied, Cell::Occupied, Cell::Free, Cell::Occupied].to_vec();
        let g = OccupancyGrid::new(0.5, Point2::new(1.0, 2.0), 5, 1, cells).unwrap();
        assert_eq!(occupied_rects(&g), vec![(1.0, 2.0), (2.5, 2.5), (3.0, 2.0), (3.5, 2.5)]);
        // A checkerboard of 400 x 400: 80 000 single-cell runs at full
        // resolution, fewer than the bound after coarsening.
        let n = 400;
        let cells = (0..n * n).map(|i| if (i % n + i / n) % 2 == 0 { Cell::Occupied } else { Cell::Free }).collect();
        let g = OccupancyGrid::new(0.05, Point2::new(0.0, 0.0), n, n, cells).unwrap();
        let r = occupied_rects(&g);
        assert!(r.len() / 2 <= MAX_MAP_RECTS, "{}", r.len() / 2);
        assert!(!r.is_empty());
    }
}
