//! Figures as data, drawn with `plotters` to PNG and SVG.
//!
//! A [`Figure`] is one or more [`Chart`] panels of [`Series`]; [`save`]
//! renders it twice, to `<stem>.png` (bitmap backend) and `<stem>.svg`.
//! Text uses DejaVu Sans, embedded in the binary and registered with
//! plotters' `ab_glyph` font table, so no system fonts or fontconfig are
//! needed and the bitmaps come out the same on every machine.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{Error, Result};

/// DejaVu Sans (Bitstream Vera license, `assets/DejaVuSans-LICENSE.txt`),
/// from Debian's fonts-dejavu-core.
static DEJAVU_SANS: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name every text style here asks for.
const FONT: &str = "sans-serif";

pub(crate) fn register_font() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        ok = plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU_SANS).is_ok();
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Plot { path: PathBuf::from("assets/DejaVuSans.ttf"), message: "the embedded font does not parse".into() })
    }
}

/// Colours used across the reports, distinguishable in print.
pub mod colors {
    use plotters::style::RGBColor;
    /// Blue.
    pub const BLUE: RGBColor = RGBColor(31, 119, 180);
    /// Orange.
    pub const ORANGE: RGBColor = RGBColor(255, 127, 14);
    /// Green.
    pub const GREEN: RGBColor = RGBColor(44, 160, 44);
    /// Red.
    pub const RED: RGBColor = RGBColor(214, 39, 40);
    /// Purple.
    pub const PURPLE: RGBColor = RGBColor(148, 103, 189);
    /// Brown.
    pub const BROWN: RGBColor = RGBColor(140, 86, 75);
    /// Grey.
    pub const GREY: RGBColor = RGBColor(127, 127, 127);
    /// Near black.
    pub const BLACK: RGBColor = RGBColor(20, 20, 20);
    /// Cyan.
    pub const CYAN: RGBColor = RGBColor(23, 190, 207);
    /// Olive.
    pub const OLIVE: RGBColor = RGBColor(188, 189, 34);
    /// Pink.
    pub const PINK: RGBColor = RGBColor(227, 119, 194);
}

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    /// A polyline of this stroke width, px.
    Line(u32),
    /// A dashed polyline of this stroke width, px.
    Dashed(u32),
    /// Filled dots of this radius, px; the alpha (0-1) lets dense clouds show density.
    Dots(u32, f64),
    /// Crosses of this size, px.
    Crosses(u32),
    /// Filled triangles of this size, px.
    Triangles(u32),
    /// Bars of this width (data units) from y = 0 to each point's y.
    Bars(f64),
    /// Vertical error bars: point `i` spans `y - half[i] .. y + half[i]`.
    ErrorBars(Vec<f64>),
    /// Separate segments: points 0-1, 2-3, ... (walls, outlines), this width.
    Segments(u32),
    /// A text label at each point (beacon names), this font size, px.
    Text(Vec<String>, u32),
    /// Filled rectangles: points 0-1, 2-3, ... are opposite corners
    /// (occupied map cells).
    Rects,
}

/// One data series of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; `None` leaves it out of the legend.
    pub label: Option<String>,
    /// Colour.
    pub color: RGBColor,
    /// Drawing style.
    pub style: Style,
    /// Data points, in chart coordinates.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series with a legend entry.
    pub fn new(label: impl Into<String>, color: RGBColor, style: Style, points: Vec<(f64, f64)>) -> Self {
        Series { label: Some(label.into()), color, style, points }
    }

    /// A series left out of the legend.
    pub fn unlabelled(color: RGBColor, style: Style, points: Vec<(f64, f64)>) -> Self {
        Series { label: None, color, style, points }
    }
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    /// Inside the plot, top right.
    UpperRight,
    /// Inside the plot, top left.
    UpperLeft,
    /// Inside the plot, bottom right.
    LowerRight,
    /// Inside the plot, bottom left.
    LowerLeft,
    /// No legend.
    None,
}

/// One panel: axes with labels (units included by the caller), a title, a
/// grid, series and a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Panel title.
    pub title: String,
    /// x-axis label, with unit.
    pub x_label: String,
    /// y-axis label, with unit.
    pub y_label: String,
    /// x range.
    pub x_range: (f64, f64),
    /// y range.
    pub y_range: (f64, f64),
    /// Series, drawn in order.
    pub series: Vec<Series>,
    /// Legend position.
    pub legend: Legend,
}

impl Chart {
    /// A chart with ranges fitted to its series plus `pad` (a fraction of the span) on each side.
    pub fn fitted(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>, series: Vec<Series>, pad: f64) -> Self {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for s in &series {
            let half: &[f64] = match &s.style {
                Style::ErrorBars(h) => h,
                _ => &[],
            };
            for (i, &(x, y)) in s.points.iter().enumerate() {
                let h = half.get(i).copied().unwrap_or(0.0);
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y - h);
                y1 = y1.max(y + h);
                if let Style::Bars(w) = s.style {
                    x0 = x0.min(x - w);
                    x1 = x1.max(x + w);
                    y0 = y0.min(0.0);
                }
            }
        }
        if !(x0.is_finite() && x1.is_finite()) {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let padded = |a: f64, b: f64| {
            let span = if b > a { b - a } else { 1.0 };
            (a - pad * span, b + pad * span)
        };
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_range: padded(x0, x1),
            y_range: padded(y0, y1),
            series,
            legend: Legend::UpperRight,
        }
    }

    /// The same chart with another legend position.
    pub fn with_legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }

    /// The same chart with these ranges.
    pub fn with_ranges(mut self, x: (f64, f64), y: (f64, f64)) -> Self {
        self.x_range = x;
        self.y_range = y;
        self
    }
}

/// A figure: panels laid out in `cols` columns, `width` x `height` px.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Columns of the panel grid.
    pub cols: usize,
    /// The panels, row by row.
    pub panels: Vec<Chart>,
}

impl Figure {
    /// A one-panel figure.
    pub fn single(chart: Chart, width: u32, height: u32) -> Self {
        Figure { width, height, cols: 1, panels: vec![chart] }
    }
}

fn font(size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().color(&colors::BLACK)
}

/// A tick label with as few decimals as the axis span needs.
fn tick(v: f64, range: (f64, f64)) -> String {
    let span = (range.1 - range.0).abs();
    let decimals = if span >= 20.0 { 0 } else if span >= 2.0 { 1 } else { 2 };
    // Avoid "-0".
    let v = if v.abs() < 1e-9 * span.max(1.0) { 0.0 } else { v };
    let s = format!("{v:.decimals$}");
    match s.strip_suffix(".0") {
        Some(t) if decimals == 1 => t.to_string(),
        _ => s,
    }
}

/// Where a chart's plotting area (inside the axes) landed in the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotArea {
    /// Pixel columns of the left and right edges.
    pub x_px: (i32, i32),
    /// Pixel rows of the top and bottom edges.
    pub y_px: (i32, i32),
    /// The x range shown, data units.
    pub x_range: (f64, f64),
    /// The y range shown, data units.
    pub y_range: (f64, f64),
}

impl PlotArea {
    /// The pixel `(column, row)` where data point `(x, y)` is drawn; outside
    /// the area for points outside the ranges.
    pub fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let u = (x - self.x_range.0) / (self.x_range.1 - self.x_range.0);
        let v = (y - self.y_range.0) / (self.y_range.1 - self.y_range.0);
        let col = self.x_px.0 as f64 + u * (self.x_px.1 - self.x_px.0) as f64;
        let row = self.y_px.1 as f64 - v * (self.y_px.1 - self.y_px.0) as f64;
        (col, row)
    }
}

fn draw_chart<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, c: &Chart, scale: f64) -> std::result::Result<PlotArea, String> {
    let px = |v: f64| (v * scale).round().max(1.0) as u32;
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(&c.title, font(px(22.0)))
        .margin(px(12.0))
        .x_label_area_size(px(52.0))
        .y_label_area_size(px(72.0))
        .build_cartesian_2d(c.x_range.0..c.x_range.1, c.y_range.0..c.y_range.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .x_label_formatter(&|v| tick(*v, c.x_range))
        .y_label_formatter(&|v| tick(*v, c.y_range))
        .label_style(font(px(15.0)))
        .axis_desc_style(font(px(17.0)))
        .bold_line_style(colors::GREY.mix(0.25))
        .light_line_style(colors::GREY.mix(0.08))
        .draw()
        .map_err(err)?;
    for s in &c.series {
        draw_series(&mut chart, s, c.x_range, &px)?;
    }
    let (cols, rows) = chart.plotting_area().get_pixel_range();
    let placed = PlotArea { x_px: (cols.start, cols.end), y_px: (rows.start, rows.end), x_range: c.x_range, y_range: c.y_range };
    let pos = match c.legend {
        Legend::UpperRight => SeriesLabelPosition::UpperRight,
        Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
        Legend::LowerRight => SeriesLabelPosition::LowerRight,
        Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
        Legend::None => return Ok(placed),
    };
    if c.series.iter().any(|s| s.label.is_some()) {
        chart
            .configure_series_labels()
            .position(pos)
            .margin(px(10.0))
            .label_font(font(px(15.0)))
            .background_style(WHITE.mix(0.85))
            .border_style(colors::GREY)
            .draw()
            .map_err(err)?;
    }
    Ok(placed)
}

/// Draws one series on `chart` and, when it has a label, its legend entry;
/// `x_range` sizes the error bars' caps, `px` scales pixel sizes.
fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    s: &Series,
    x_range: (f64, f64),
    px: &dyn Fn(f64) -> u32,
) -> std::result::Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let color = s.color;
    let labelled = s.label.is_some();
    let w = |v: u32| px(v as f64);
    let anno = match &s.style {
        Style::Line(width) => {
            let st = color.stroke_width(w(*width));
            let a = chart.draw_series(LineSeries::new(s.points.iter().copied(), st)).map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], st));
            }
            a
        }
        Style::Dashed(width) => {
            let st = color.stroke_width(w(*width));
            let a = chart
                .draw_series(DashedLineSeries::new(s.points.iter().copied(), w(7), w(5), st))
                .map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (7, 0)], st)
                        + PathElement::new(vec![(12, 0), (19, 0)], st)
                });
            }
            a
        }
        Style::Dots(r, alpha) => {
            let (r, st) = (w(*r), color.mix(*alpha).filled());
            let a = chart.draw_series(s.points.iter().map(|&p| Circle::new(p, r, st))).map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| Circle::new((x + 11, y), r.max(3), color.filled()));
            }
            a
        }
        Style::Crosses(size) => {
            let (size, st) = (w(*size), color.stroke_width(w(3)));
            let a = chart.draw_series(s.points.iter().map(|&p| Cross::new(p, size, st))).map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| Cross::new((x + 11, y), 6, st));
            }
            a
        }
        Style::Triangles(size) => {
            let (size, st) = (w(*size), color.filled());
            let a = chart.draw_series(s.points.iter().map(|&p| TriangleMarker::new(p, size, st))).map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| TriangleMarker::new((x + 11, y), 7, st));
            }
            a
        }
        Style::Bars(width) => {
            let half = width / 2.0;
            let st = color.mix(0.6).filled();
            let a = chart
                .draw_series(s.points.iter().map(|&(x, y)| Rectangle::new([(x - half, 0.0), (x + half, y)], st)))
                .map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| Rectangle::new([(x + 4, y - 6), (x + 18, y + 6)], st));
            }
            a
        }
        Style::ErrorBars(half) => {
            let st = color.stroke_width(w(2));
            let cap = 0.006 * (x_range.1 - x_range.0);
            let bars = s.points.iter().zip(half).flat_map(|(&(x, y), &h)| {
                [
                    PathElement::new(vec![(x, y - h), (x, y + h)], st),
                    PathElement::new(vec![(x - cap, y - h), (x + cap, y - h)], st),
                    PathElement::new(vec![(x - cap, y + h), (x + cap, y + h)], st),
                ]
            });
            let a = chart.draw_series(bars).map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| PathElement::new(vec![(x + 11, y - 7), (x + 11, y + 7)], st));
            }
            a
        }
        Style::Segments(width) => {
            let st = color.stroke_width(w(*width));
            let a = chart
                .draw_series(s.points.chunks_exact(2).map(|p| PathElement::new(vec![p[0], p[1]], st)))
                .map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], st));
            }
            a
        }
        Style::Rects => {
            let st = color.filled();
            let a = chart
                .draw_series(s.points.chunks_exact(2).map(|p| Rectangle::new([p[0], p[1]], st)))
                .map_err(err)?;
            if labelled {
                a.legend(move |(x, y)| Rectangle::new([(x + 4, y - 6), (x + 18, y + 6)], st));
            }
            a
        }
        Style::Text(labels, size) => {
            let f = font(w(*size));
            chart
                .draw_series(s.points.iter().zip(labels).map(|(&p, l)| Text::new(l.clone(), p, f.clone())))
                .map_err(err)?
        }
    };
    if let Some(l) = &s.label {
        anno.label(l.clone());
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> std::result::Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let cols = fig.cols.max(1);
    let rows = fig.panels.len().div_ceil(cols).max(1);
    // Fonts and margins grow with the panel, so a grid of small panels stays legible.
    let panel_w = fig.width as f64 / cols as f64;
    let panel_h = fig.height as f64 / rows as f64;
    let scale = (panel_w / 850.0).min(panel_h / 620.0).clamp(0.8, 1.4);
    let areas = root.split_evenly((rows, cols));
    for (area, chart) in areas.iter().zip(&fig.panels) {
        draw_chart(area, chart, scale)?;
    }
    root.present().map_err(|e| e.to_string())
}

fn draw_stacked<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[(Chart, u32)], scale: f64) -> std::result::Result<Vec<PlotArea>, String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut placed = Vec::new();
    let mut rest = root;
    for (i, (chart, height)) in panels.iter().enumerate() {
        if i + 1 == panels.len() {
            placed.push(draw_chart(&rest, chart, scale)?);
            break;
        }
        let (top, bottom) = rest.split_vertically(*height);
        placed.push(draw_chart(&top, chart, scale)?);
        rest = bottom;
    }
    rest.present().map_err(|e| e.to_string())?;
    Ok(placed)
}

/// Draws `panels`, each `(chart, height in px)`, stacked top to bottom in
/// one figure `width` px wide, fonts and margins times `scale`, to `path`:
/// a PNG for `.png`, an SVG for `.svg` (either case). Returns where each
/// panel's plotting area landed.
///
/// Errors: [`Error::Plot`] naming `path` for any other extension, for no
/// panel, or when drawing fails; [`Error::Io`] when the SVG cannot be written.
pub fn save_stacked(path: &Path, width: u32, scale: f64, panels: &[(Chart, u32)]) -> Result<Vec<PlotArea>> {
    let plot_err = |message: String| Error::Plot { path: path.to_path_buf(), message };
    if panels.is_empty() {
        return Err(plot_err("a figure needs at least one panel".into()));
    }
    register_font()?;
    let height: u32 = panels.iter().map(|p| p.1).sum();
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("png") => draw_stacked(BitMapBackend::new(path, (width, height)).into_drawing_area(), panels, scale).map_err(plot_err),
        Some("svg") => {
            let mut text = String::new();
            let placed = draw_stacked(SVGBackend::with_string(&mut text, (width, height)).into_drawing_area(), panels, scale).map_err(plot_err)?;
            crate::report::write_file(path, text.as_bytes())?;
            Ok(placed)
        }
        _ => Err(plot_err("unknown image type: the file name must end in .png or .svg".into())),
    }
}

/// Draws `fig` to `dir/<stem>.png` and `dir/<stem>.svg`; returns both paths.
pub fn save(fig: &Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    register_font()?;
    let png = dir.join(format!("{stem}.png"));
    draw_figure(BitMapBackend::new(&png, (fig.width, fig.height)).into_drawing_area(), fig)
        .map_err(|message| Error::Plot { path: png.clone(), message })?;
    let svg = dir.join(format!("{stem}.svg"));
    let mut text = String::new();
    draw_figure(SVGBackend::with_string(&mut text, (fig.width, fig.height)).into_drawing_area(), fig)
        .map_err(|message| Error::Plot { path: svg.clone(), message })?;
    crate::report::write_file(&svg, text.as_bytes())?;
    Ok(vec![png, svg])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_with_the_embedded_font() {
        register_font().unwrap();
        let chart = Chart::fitted("A title", "x [m]", "y [m]", vec![Series::new("s", colors::BLUE, Style::Line(2), vec![(0.0, 0.0), (1.0, 1.0)])], 0.0);
        let fig = Figure::single(chart, 400, 300);
        let mut buf = vec![0u8; 400 * 300 * 3];
        draw_figure(BitMapBackend::with_buffer(&mut buf, (400, 300)).into_drawing_area(), &fig).unwrap();
        // The title row, centred: dark glyph pixels on white.
        let dark = (0..30usize)
            .flat_map(|y| (150..250usize).map(move |x| (y * 400 + x) * 3))
            .filter(|&i| buf[i] < 100 && buf[i + 1] < 100 && buf[i + 2] < 100)
            .count();
        assert!(dark > 20, "{dark} dark pixels where the title should be");
    }

    #[test]
    fn tick_labels_use_the_decimals_the_span_needs() {
        assert_eq!(tick(-50.0, (-90.0, -40.0)), "-50");
        assert_eq!(tick(2.5, (0.0, 8.0)), "2.5");
        assert_eq!(tick(2.0, (0.0, 8.0)), "2");
        assert_eq!(tick(0.25, (0.0, 1.0)), "0.25");
        assert_eq!(tick(-1e-17, (-0.5, 0.5)), "0.00");
        assert_eq!(tick(-1e-17, (-1.0, 1.0)), "0");
    }
}
