//! Occupancy grid files: ROS `map_server` maps (a YAML file naming a PGM or
//! PNG image) read and written, and the Daniş et al. `.occ` grids read.
//!
//! This is the workspace's one map reader: the CLI, the experiments and the
//! ROS node (`beaconloc_ros::map`, which turns the grid into a
//! `nav_msgs/OccupancyGrid`) all read `map.yaml` through [`read_map`].
//!
//! ROS map format (`map_server` / nav2 `map_io`): `image` (relative to the
//! YAML file), `resolution` (m per pixel), `origin` `[x, y, yaw]` (the
//! lower-left pixel's lower-left corner in the map frame), `negate`,
//! `occupied_thresh`, `free_thresh`, `mode` (`trinary` default, `scale`,
//! `raw`). The rules [`read_map`] applies, the strictest of the readers it
//! replaced where they differed:
//! - `resolution` finite and > 0; `origin` three numbers, x and y finite,
//!   and `yaw = 0` (a rotated grid would need every lookup rotated);
//! - `0 <= free_thresh < occupied_thresh <= 1` (defaults 0.196 and 0.65);
//! - `negate` 0 or 1 (or `false` / `true`), default 0;
//! - `mode` `trinary`, `scale` (read as trinary: cells have three states)
//!   or `raw`;
//! - the image PNG or Netpbm (PGM P2/P5, also PBM, PPM, PAM), found by its
//!   content, 8 bits per channel (16-bit images are refused: convert them);
//!   a PGM with maxval below 255 is scaled to 0-255 (rounded).
//!
//! A pixel's occupancy is `(255 - mean of its colour channels) / 255`
//! (inverted with `negate`; the mean is exact, not rounded); above
//! `occupied_thresh` it is occupied, below `free_thresh` free, else unknown;
//! a fully transparent pixel is unknown. In `raw` mode the pixel value is
//! the occupancy in percent (above 100: unknown). The image's top row is
//! the map's top (largest y).
//!
//! Reference: ROS `map_server` documentation ("YAML format"); nav2
//! `nav2_map_server/src/map_io.cpp`.

use std::fs;
use std::path::{Path, PathBuf};

use beaconloc::world::grid::{Cell, OccupancyGrid};
use beaconloc::Point2;
use serde::Deserialize;

use crate::IoError;

type Result<T> = std::result::Result<T, IoError>;

/// The map file name inside a scenario folder.
pub const MAP_FILE: &str = "map.yaml";

#[derive(Debug, Deserialize)]
struct MapYaml {
    image: String,
    resolution: f64,
    origin: Vec<f64>,
    #[serde(default)]
    negate: NegateFlag,
    #[serde(default = "default_occupied")]
    occupied_thresh: f64,
    #[serde(default = "default_free")]
    free_thresh: f64,
    #[serde(default)]
    mode: Option<String>,
}

fn default_occupied() -> f64 {
    0.65
}
fn default_free() -> f64 {
    0.196
}

/// `negate` is written as 0/1 by map_saver and as a boolean by hand.
#[derive(Debug, Default, Deserialize)]
#[serde(untagged)]
enum NegateFlag {
    #[default]
    Missing,
    Int(i64),
    Bool(bool),
}

fn yaml_err(path: &Path, why: impl Into<String>) -> IoError {
    IoError::Yaml { path: path.to_path_buf(), line: None, why: why.into() }
}

fn image_err(path: &Path, why: impl std::fmt::Display) -> IoError {
    IoError::Io { path: path.to_path_buf(), source: std::io::Error::new(std::io::ErrorKind::InvalidData, why.to_string()) }
}

/// Reads a ROS `map_server` map: the YAML file at `yaml_path` and the image
/// it names (PGM or PNG).
///
/// Requires a map by the rules of the module docs. Errors name the file:
/// invalid YAML, a missing key, a non-finite or non-positive resolution,
/// an origin that is not `[x, y, yaw]` with `yaw = 0`, thresholds outside
/// `0 <= free < occupied <= 1`, a `negate` other than 0 or 1, an unknown
/// `mode`, an image that is missing, cannot be decoded or has more than 8
/// bits per channel.
///
/// ```no_run
/// let grid = beaconloc_io::read_map("scenario/map.yaml".as_ref())?;
/// eprintln!("{} x {} cells of {} m", grid.width(), grid.height(), grid.resolution_m());
/// # Ok::<(), beaconloc_io::IoError>(())
/// ```
pub fn read_map(yaml_path: &Path) -> Result<OccupancyGrid> {
    let text = fs::read_to_string(yaml_path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => IoError::MissingFile { path: yaml_path.to_path_buf(), needed_for: "the occupancy grid".into() },
        _ => IoError::Io { path: yaml_path.to_path_buf(), source: e },
    })?;
    let spec = parse_map_yaml(&text, yaml_path)?;
    let image_path: PathBuf = yaml_path.parent().unwrap_or(Path::new(".")).join(&spec.image);
    let bytes = fs::read(&image_path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => {
            IoError::MissingFile { path: image_path.clone(), needed_for: format!("the map image named in {}", yaml_path.display()) }
        }
        _ => IoError::Io { path: image_path.clone(), source: e },
    })?;
    grid_from_image(&spec, &bytes, yaml_path, &image_path)
}

/// [`read_map`] on bytes in memory: `yaml` as the file `yaml_path` and
/// `image` as the image it names (whatever its name), with the same rules
/// (for tests and fuzzing).
pub fn read_map_bytes(yaml: &[u8], image: &[u8], yaml_path: &Path) -> Result<OccupancyGrid> {
    let text = std::str::from_utf8(yaml).map_err(|e| yaml_err(yaml_path, format!("not UTF-8: {e}")))?;
    let spec = parse_map_yaml(text, yaml_path)?;
    let image_path = yaml_path.parent().unwrap_or(Path::new(".")).join(&spec.image);
    grid_from_image(&spec, image, yaml_path, &image_path)
}

/// The most cells a map may have (a 500 m square at 5 cm, or 10 km at
/// 1 m): the grid, the likelihood field and the image buffers are a few
/// bytes a cell each.
pub const MAX_MAP_CELLS: u64 = 100_000_000;

/// A map YAML's settings, checked.
struct MapSpec {
    image: String,
    resolution: f64,
    origin: (f64, f64),
    free: f64,
    occ: f64,
    negate: bool,
    raw: bool,
}

fn parse_map_yaml(text: &str, yaml_path: &Path) -> Result<MapSpec> {
    let y: MapYaml = serde_yaml_ng::from_str(text).map_err(|e| IoError::Yaml {
        path: yaml_path.to_path_buf(),
        line: e.location().map(|l| l.line() as u64),
        why: e.to_string(),
    })?;
    if !(y.resolution.is_finite() && y.resolution > 0.0) {
        return Err(yaml_err(yaml_path, format!("resolution {} must be a finite number > 0", y.resolution)));
    }
    let origin = match y.origin.as_slice() {
        [x, y, yaw] if x.is_finite() && y.is_finite() && *yaw == 0.0 => (*x, *y),
        [_, _, yaw] if *yaw != 0.0 => {
            return Err(yaml_err(yaml_path, format!("origin yaw {yaw}: only unrotated maps (yaw 0) are supported")))
        }
        other => return Err(yaml_err(yaml_path, format!("origin {other:?}: expected [x, y, yaw] with finite x, y"))),
    };
    let (free, occ) = (y.free_thresh, y.occupied_thresh);
    if !(free.is_finite() && occ.is_finite() && 0.0 <= free && free < occ && occ <= 1.0) {
        return Err(yaml_err(yaml_path, format!("thresholds free {free}, occupied {occ}: need 0 <= free_thresh < occupied_thresh <= 1")));
    }
    let negate = match y.negate {
        NegateFlag::Missing | NegateFlag::Int(0) | NegateFlag::Bool(false) => false,
        NegateFlag::Int(1) | NegateFlag::Bool(true) => true,
        NegateFlag::Int(v) => return Err(yaml_err(yaml_path, format!("negate {v}: expected 0 or 1"))),
    };
    let raw = match y.mode.as_deref() {
        None | Some("trinary") | Some("scale") => false,
        Some("raw") => true,
        Some(other) => return Err(yaml_err(yaml_path, format!("mode `{other}` (valid: trinary, scale, raw)"))),
    };
    Ok(MapSpec { image: y.image, resolution: y.resolution, origin, free, occ, negate, raw })
}

/// The grid of `spec` from the image's bytes (`image_path` names them in
/// errors). The decoder is bounded: an image header claiming more than
/// [`MAX_MAP_CELLS`] pixels is refused before its pixels are allocated.
fn grid_from_image(spec: &MapSpec, bytes: &[u8], yaml_path: &Path, image_path: &Path) -> Result<OccupancyGrid> {
    let (free, occ, negate, raw) = (spec.free, spec.occ, spec.negate, spec.raw);
    let reader = || -> Result<image::ImageReader<std::io::Cursor<&[u8]>>> {
        let mut r = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| IoError::Io { path: image_path.to_path_buf(), source: e })?;
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(MAX_MAP_CELLS * 4);
        r.limits(limits);
        Ok(r)
    };
    let (w, h) = reader()?.into_dimensions().map_err(|e| image_err(image_path, e))?;
    if w as u64 * h as u64 > MAX_MAP_CELLS {
        return Err(image_err(image_path, format!("{w} x {h} pixels, more than a map may have ({MAX_MAP_CELLS} cells)")));
    }
    let img = reader()?.decode().map_err(|e| image_err(image_path, e))?;
    if !matches!(img.color(), image::ColorType::L8 | image::ColorType::La8 | image::ColorType::Rgb8 | image::ColorType::Rgba8) {
        return Err(image_err(image_path, format!("{:?} image: only 8 bits per channel are supported (convert it to 8-bit)", img.color())));
    }
    let has_alpha = img.color().has_alpha();
    let channels = if img.color().has_color() { 3u32 } else { 1 };
    let rgba = img.to_rgba8();
    let (w, h) = (rgba.width() as usize, rgba.height() as usize);
    let mut cells = vec![Cell::Unknown; w * h];
    for (px, py, p) in rgba.enumerate_pixels() {
        let [r, g, b, a] = p.0;
        let mean = if channels == 3 { (r as u32 + g as u32 + b as u32) as f64 / 3.0 } else { r as f64 };
        let cell = if has_alpha && a == 0 {
            Cell::Unknown
        } else if raw {
            // Raw: the pixel is the occupancy in percent; 255 (-1) is unknown.
            let v = if negate { 255.0 - mean } else { mean };
            if v > 100.0 {
                Cell::Unknown
            } else if v >= occ * 100.0 {
                Cell::Occupied
            } else if v <= free * 100.0 {
                Cell::Free
            } else {
                Cell::Unknown
            }
        } else {
            let o = if negate { mean / 255.0 } else { (255.0 - mean) / 255.0 };
            if o > occ {
                Cell::Occupied
            } else if o < free {
                Cell::Free
            } else {
                Cell::Unknown
            }
        };
        // Image row 0 is the top of the map; grid row 0 is the bottom.
        cells[(h - 1 - py as usize) * w + px as usize] = cell;
    }
    OccupancyGrid::new(spec.resolution, Point2::new(spec.origin.0, spec.origin.1), w, h, cells).map_err(|e| yaml_err(yaml_path, e.to_string()))
}

/// The occupancy grid of a scenario folder: `dir/map.yaml` (and the image
/// it names) read with [`read_map`], or `None` when the folder has no
/// `map.yaml`.
///
/// Requires nothing; a `map.yaml` that is present but invalid (or names a
/// missing image) is an error naming the file, never a silent `None`.
///
/// Reference: ROS `map_server` YAML format; dataset-format.md (`map.yaml`).
///
/// ```no_run
/// if let Some(grid) = beaconloc_io::read_scenario_map("scenarios/s1".as_ref())? {
///     eprintln!("{} x {} cells", grid.width(), grid.height());
/// }
/// # Ok::<(), beaconloc_io::IoError>(())
/// ```
pub fn read_scenario_map(dir: &Path) -> Result<Option<OccupancyGrid>> {
    let yaml = dir.join(MAP_FILE);
    match fs::metadata(&yaml) {
        Ok(_) => read_map(&yaml).map(Some),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(IoError::Io { path: yaml, source: e }),
    }
}

/// Writes `grid` as a ROS map: `dir/<stem>.pgm` (binary PGM: 254 free, 0
/// occupied, 205 unknown, as map_saver writes) and `dir/<stem>.yaml`
/// (`free_thresh` 0.196, `occupied_thresh` 0.65, trinary), which
/// [`read_map`] reads back to the same grid. Returns the YAML path.
pub fn write_map(dir: &Path, stem: &str, grid: &OccupancyGrid) -> Result<PathBuf> {
    fs::create_dir_all(dir).map_err(|e| IoError::Io { path: dir.to_path_buf(), source: e })?;
    let (w, h) = (grid.width(), grid.height());
    let mut buf = vec![0u8; w * h];
    for cy in 0..h {
        for cx in 0..w {
            buf[(h - 1 - cy) * w + cx] = match grid.cells()[cy * w + cx] {
                Cell::Free => 254,
                Cell::Occupied => 0,
                Cell::Unknown => 205,
            };
        }
    }
    let pgm = dir.join(format!("{stem}.pgm"));
    let (tmp, file) = crate::safe::create_temp_beside(&pgm)?;
    {
        use image::ImageEncoder;
        let enc = image::codecs::pnm::PnmEncoder::new(std::io::BufWriter::new(file)).with_subtype(
            image::codecs::pnm::PnmSubtype::Graymap(image::codecs::pnm::SampleEncoding::Binary),
        );
        if let Err(e) = enc.write_image(&buf, w as u32, h as u32, image::ExtendedColorType::L8) {
            let _ = fs::remove_file(&tmp);
            return Err(image_err(&tmp, e));
        }
    }
    fs::rename(&tmp, &pgm).map_err(|e| IoError::Io { path: pgm.clone(), source: e })?;
    let o = grid.origin();
    let yaml = format!(
        "image: {stem}.pgm\nmode: trinary\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        crate::format_f64(grid.resolution_m()),
        crate::format_f64(o.x),
        crate::format_f64(o.y)
    );
    let path = dir.join(format!("{stem}.yaml"));
    crate::safe::write_bytes_atomic(&path, yaml.as_bytes())?;
    Ok(path)
}

fn occ_err(path: &Path, line: u64, value: &str, why: impl Into<String>) -> IoError {
    IoError::Parse { path: path.to_path_buf(), line, column: None, field_index: None, value: value.to_string(), why: why.into() }
}

fn parse_pair(text: &str) -> Option<(f64, f64)> {
    let inner = text.trim().strip_prefix('[')?.strip_suffix(']')?;
    let mut it = inner.split(',').map(|v| v.trim().parse::<f64>());
    let (a, b) = (it.next()?.ok()?, it.next()?.ok()?);
    if it.next().is_some() || !a.is_finite() || !b.is_finite() {
        return None;
    }
    Some((a, b))
}

/// Reads a Daniş et al. occupancy grid (`occ/tetam_<res>.occ` of the
/// Position-Annotated BLE RSSI Dataset).
///
/// Format: a header `[[x_min, y_min], [x_max, y_max]]::<cell size>`, then one
/// line per cell, `[x, y]::<0|1>`, where `(x, y)` is the cell's centre in
/// metres, a multiple of the cell size. In these files 1 marks furniture
/// and walls and 0 walkable floor: checked against the dataset's own camera
/// ground truth, 98.7 % of the 16,004 tracked positions of the nine tracks
/// fall in 0-cells of the 0.1 m grid (the dataset's notes say the opposite).
/// Cells missing from the file are unknown.
///
/// Errors name the file and line: a malformed header or cell line, a
/// coordinate that is not on the grid, a value other than 0 or 1, a cell
/// given twice.
pub fn read_danis_occ(path: &Path) -> Result<OccupancyGrid> {
    let text = fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => IoError::MissingFile { path: path.to_path_buf(), needed_for: "the occupancy grid".into() },
        _ => IoError::Io { path: path.to_path_buf(), source: e },
    })?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(IoError::Empty { path: path.to_path_buf() });
    };
    let res: f64 = header
        .rsplit_once("::")
        .and_then(|(_, r)| r.trim().parse::<f64>().ok())
        .filter(|r| r.is_finite() && *r > 0.0)
        .ok_or_else(|| occ_err(path, 1, header, "is not a header `[[x_min, y_min], [x_max, y_max]]::<cell size>` with a cell size > 0"))?;
    let mut cells: Vec<(i64, i64, Cell, u64)> = Vec::new();
    for (i, line) in lines {
        let n = i as u64 + 1;
        let (coord, value) = line.rsplit_once("::").ok_or_else(|| occ_err(path, n, line, "is not `[x, y]::<0|1>`"))?;
        let (x, y) = parse_pair(coord).ok_or_else(|| occ_err(path, n, coord, "is not `[x, y]` with two finite numbers"))?;
        let cell = match value.trim() {
            "0" => Cell::Free,
            "1" => Cell::Occupied,
            other => return Err(occ_err(path, n, other, "is not 0 (free) or 1 (occupied)")),
        };
        let (gx, gy) = ((x / res).round(), (y / res).round());
        if (gx * res - x).abs() > 1e-6 * res.max(1.0) || (gy * res - y).abs() > 1e-6 * res.max(1.0) || gx.abs() > 1e7 || gy.abs() > 1e7 {
            return Err(occ_err(path, n, coord, format!("is not a multiple of the cell size {res} (or too far out)")));
        }
        cells.push((gx as i64, gy as i64, cell, n));
    }
    if cells.is_empty() {
        return Err(IoError::Empty { path: path.to_path_buf() });
    }
    let (x0, x1) = (cells.iter().map(|c| c.0).min().unwrap_or(0), cells.iter().map(|c| c.0).max().unwrap_or(0));
    let (y0, y1) = (cells.iter().map(|c| c.1).min().unwrap_or(0), cells.iter().map(|c| c.1).max().unwrap_or(0));
    let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
    // A few stray far-away cells must not allocate a continent.
    const MAX_CELLS: usize = 100_000_000;
    if w.checked_mul(h).is_none_or(|n| n > MAX_CELLS) {
        return Err(occ_err(path, 1, header, format!("the cells span {w} x {h}, more than {MAX_CELLS} cells")));
    }
    let mut grid = vec![Cell::Unknown; w * h];
    let mut seen: Vec<u64> = vec![0; w * h];
    for (gx, gy, cell, n) in cells {
        let k = (gy - y0) as usize * w + (gx - x0) as usize;
        if seen[k] != 0 {
            return Err(occ_err(path, n, &format!("[{}, {}]", gx as f64 * res, gy as f64 * res), format!("is given twice (first on line {})", seen[k])));
        }
        seen[k] = n;
        grid[k] = cell;
    }
    let origin = Point2::new((x0 as f64 - 0.5) * res, (y0 as f64 - 0.5) * res);
    OccupancyGrid::new(res, origin, w, h, grid).map_err(|e| occ_err(path, 1, header, e.to_string()))
}
