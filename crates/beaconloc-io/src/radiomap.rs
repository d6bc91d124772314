//! Radio-map files: `radiomap.csv` in a scenario folder (or anywhere), a
//! learned [`RssiMap`] on its grid.
//!
//! Columns `beacon,x,y,mean_dbm,sd_db,p_heard`: one row per beacon and grid
//! cell (the cell's centre in m), for every beacon the same regular grid.
//! The reader infers the grid from the coordinates and checks that every
//! cell of every beacon is there exactly once. Beacon ids name the
//! scenario's beacons; a beacon of the scenario the file does not map is an
//! error, rows of a beacon the scenario does not have are skipped and
//! counted.
//!
//! Bounded: a file with more rows than [`beaconloc::radiomap::MAX_CELLS`]
//! per beacon is refused as it is read, before anything large is held.

use std::collections::BTreeMap;
use std::path::Path;

use beaconloc::radiomap::{RssiMap, MAX_CELLS};
use beaconloc::{Beacon, Point2};

use crate::read::{open_required, Table};
use crate::write::write_atomic;
use crate::IoError;

type Result<T> = std::result::Result<T, IoError>;

/// The radio-map file name inside a scenario folder.
pub const RADIOMAP_FILE: &str = "radiomap.csv";

const HEADER: [&str; 6] = ["beacon", "x", "y", "mean_dbm", "sd_db", "p_heard"];

/// Writes `map` for `beacons` (the map's beacon order) to `path`,
/// atomically. Errors: a beacon count that differs from the map's, or the
/// file cannot be written.
pub fn write_radiomap(path: &Path, map: &RssiMap, beacons: &[Beacon]) -> Result<()> {
    if beacons.len() != map.n_beacons {
        return Err(IoError::Unwritable {
            path: path.to_path_buf(),
            line: 1,
            column: "beacon".into(),
            why: format!("the map has {} beacons, {} were given", map.n_beacons, beacons.len()),
        });
    }
    write_atomic(path, &HEADER, |w| {
        for (b, beacon) in beacons.iter().enumerate() {
            let (mean, sd, p) = map.layer(b);
            for iy in 0..map.height {
                for ix in 0..map.width {
                    let c = map.cell_center(ix, iy);
                    let i = iy * map.width + ix;
                    let fields = [
                        beacon.id.0.clone(),
                        w.coord("x", c.x)?,
                        w.coord("y", c.y)?,
                        w.num("mean_dbm", mean[i] as f64)?,
                        w.num("sd_db", sd[i] as f64)?,
                        w.num("p_heard", p[i] as f64)?,
                    ];
                    w.row(fields)?;
                }
            }
        }
        Ok(())
    })
}

/// One beacon's rows as read.
type Rows = Vec<(f64, f64, f32, f32, f32)>;

/// Reads a radio map for `beacons` from `path` (see the module docs).
/// Returns the map and the number of rows skipped (beacons not in
/// `beacons`).
pub fn read_radiomap(path: &Path, beacons: &[Beacon]) -> Result<(RssiMap, usize)> {
    let file = open_required(path, "the radio map")?;
    let mut t = Table::new(path, file)?;
    let cols = [t.required("beacon")?, t.required("x")?, t.required("y")?, t.required("mean_dbm")?, t.required("sd_db")?, t.required("p_heard")?];
    let index: BTreeMap<&str, usize> = beacons.iter().enumerate().map(|(i, b)| (b.id.0.as_str(), i)).collect();
    let mut per: Vec<Rows> = vec![Vec::new(); beacons.len()];
    let mut skipped = 0usize;
    let mut last_line = 1;
    while let Some(row) = t.next_row()? {
        last_line = row.line;
        let id = row.text(cols[0]);
        let Some(&b) = index.get(id) else {
            skipped += 1;
            continue;
        };
        let x = row.number(cols[1])?;
        let y = row.number(cols[2])?;
        let mean = row.number(cols[3])?;
        let sd = row.number(cols[4])?;
        let p = row.number(cols[5])?;
        if !(-150.0..=30.0).contains(&mean) {
            return Err(row.error(cols[3], row.text(cols[3]), "an expected RSSI must be within -150..30 dBm"));
        }
        if !(sd > 0.0 && sd <= 100.0) {
            return Err(row.error(cols[4], row.text(cols[4]), "a spread must be > 0 and <= 100 dB"));
        }
        if !(0.0..=1.0).contains(&p) {
            return Err(row.error(cols[5], row.text(cols[5]), "a probability must be within 0..1"));
        }
        if per[b].len() >= MAX_CELLS {
            return Err(row.error(cols[0], id, format!("more than {MAX_CELLS} cells for one beacon")));
        }
        per[b].push((x, y, mean as f32, sd as f32, p as f32));
    }
    let bad = |why: String| IoError::Parse { path: path.to_path_buf(), line: last_line, column: None, field_index: None, value: String::new(), why };
    if let Some((i, _)) = per.iter().enumerate().find(|(_, r)| r.is_empty()) {
        return Err(bad(format!("beacon `{}` of the scenario has no rows in the radio map", beacons[i].id.0)));
    }
    let grid = grid_of(&per[0]).map_err(|w| bad(format!("beacon `{}`: {w}", beacons[0].id.0)))?;
    let cells = grid.width * grid.height;
    let (mut mean, mut sd, mut ph) = (Vec::with_capacity(cells * beacons.len()), Vec::with_capacity(cells * beacons.len()), Vec::with_capacity(cells * beacons.len()));
    for (b, rows) in per.iter().enumerate() {
        let (mut m, mut s, mut p) = (vec![f32::NAN; cells], vec![f32::NAN; cells], vec![f32::NAN; cells]);
        let mut seen = vec![false; cells];
        for &(x, y, a, c, d) in rows {
            let i = grid.index(x, y).ok_or_else(|| bad(format!("beacon `{}`: ({x}, {y}) is not a cell centre of the first beacon's grid", beacons[b].id.0)))?;
            if std::mem::replace(&mut seen[i], true) {
                return Err(bad(format!("beacon `{}`: cell ({x}, {y}) appears twice", beacons[b].id.0)));
            }
            (m[i], s[i], p[i]) = (a, c, d);
        }
        if seen.iter().any(|s| !s) {
            return Err(bad(format!("beacon `{}`: {} of {cells} grid cells are missing", beacons[b].id.0, seen.iter().filter(|s| !**s).count())));
        }
        mean.extend(m);
        sd.extend(s);
        ph.extend(p);
    }
    let map = RssiMap::from_grid(grid.origin, grid.res, grid.width, grid.height, beacons.len(), mean, sd, ph).map_err(|e| bad(e.to_string()))?;
    Ok((map, skipped))
}

/// A regular grid recovered from cell centres.
struct Grid {
    origin: Point2,
    res: f64,
    width: usize,
    height: usize,
}

impl Grid {
    fn index(&self, x: f64, y: f64) -> Option<usize> {
        let fx = (x - self.origin.x) / self.res;
        let fy = (y - self.origin.y) / self.res;
        let (ix, iy) = (fx.round(), fy.round());
        let tol = 1e-4;
        if (fx - ix).abs() > tol || (fy - iy).abs() > tol || ix < 0.0 || iy < 0.0 || ix >= self.width as f64 || iy >= self.height as f64 {
            return None;
        }
        Some(iy as usize * self.width + ix as usize)
    }
}

/// The grid of one beacon's rows: distinct x and y values, evenly spaced
/// by the same step.
fn grid_of(rows: &Rows) -> std::result::Result<Grid, String> {
    let distinct = |v: Vec<f64>| {
        let mut v = v;
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * (1.0 + b.abs()));
        v
    };
    let xs = distinct(rows.iter().map(|r| r.0).collect());
    let ys = distinct(rows.iter().map(|r| r.1).collect());
    if xs.len() * ys.len() != rows.len() {
        return Err(format!("{} rows do not form a grid ({} distinct x by {} distinct y)", rows.len(), xs.len(), ys.len()));
    }
    let step = |v: &[f64]| (v.len() > 1).then(|| (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64);
    let res = match (step(&xs), step(&ys)) {
        (Some(a), Some(b)) if (a - b).abs() <= 1e-6 * a.max(b) => a,
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => return Err("a one-cell map has no resolution".into()),
        (Some(a), Some(b)) => return Err(format!("x spacing {a} m and y spacing {b} m differ: cells must be square")),
    };
    if res.is_nan() || res <= 0.0 {
        return Err("zero spacing".into());
    }
    Ok(Grid { origin: Point2::new(xs[0], ys[0]), res, width: xs.len(), height: ys.len() })
}

/// The radio map of the scenario folder `dir` (`dir/radiomap.csv`), if it
/// has one.
pub fn read_scenario_radiomap(dir: &Path, beacons: &[Beacon]) -> Result<Option<(RssiMap, usize)>> {
    let path = dir.join(RADIOMAP_FILE);
    if !path.is_file() {
        return Ok(None);
    }
    read_radiomap(&path, beacons).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beacons() -> Vec<Beacon> {
        vec![Beacon::new("A", 0.0, 0.0), Beacon::new("B", 4.0, 0.0)]
    }

    fn map() -> RssiMap {
        let cells = 3 * 2;
        let mean: Vec<f32> = (0..2 * cells).map(|i| -50.0 - i as f32).collect();
        RssiMap::from_grid(Point2::new(-1.0, 0.5), 0.5, 3, 2, 2, mean, vec![3.0; 12], vec![0.5; 12]).unwrap()
    }

    #[test]
    fn round_trips_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(RADIOMAP_FILE);
        let m = map();
        write_radiomap(&path, &m, &beacons()).unwrap();
        let (back, skipped) = read_radiomap(&path, &beacons()).unwrap();
        assert_eq!(skipped, 0);
        assert_eq!(back, m);
        // Another beacon order in the scenario: layers follow the ids.
        let swapped = vec![beacons()[1].clone(), beacons()[0].clone()];
        let (sw, _) = read_radiomap(&path, &swapped).unwrap();
        assert_eq!(sw.layer(0), m.layer(1));
        // A scenario beacon the file lacks is an error naming it.
        let more = vec![beacons()[0].clone(), beacons()[1].clone(), Beacon::new("C", 1.0, 1.0)];
        let e = read_radiomap(&path, &more).unwrap_err().to_string();
        assert!(e.contains("`C`"), "{e}");
        // A beacon the scenario lacks is skipped and counted.
        let (_, skipped) = read_radiomap(&path, &beacons()[..1]).unwrap();
        assert_eq!(skipped, 6);
    }

    #[test]
    fn broken_files_are_errors_with_the_place() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(RADIOMAP_FILE);
        write_radiomap(&path, &map(), &beacons()).unwrap();
        let good = std::fs::read_to_string(&path).unwrap();
        let cases = [
            (good.replacen("-50,3,0.5", "-50,3,1.5", 1), "probability"),
            (good.replacen("-50,3,0.5", "-50,0,0.5", 1), "spread"),
            (good.replacen("-50,3,0.5", "NaN,3,0.5", 1), "line 2"),
            (good.replacen("-50,3,0.5", "-500,3,0.5", 1), "-150..30"),
            (good.lines().take(6).collect::<Vec<_>>().join("\n"), "`B` of the scenario has no rows"),
            (good.lines().enumerate().filter(|(i, _)| *i != 3).map(|(_, l)| l).collect::<Vec<_>>().join("\n"), "do not form a grid"),
            (good.replacen("A,-1,0.5", "A,-1.2,0.5", 1), "grid"),
        ];
        for (text, want) in cases {
            std::fs::write(&path, &text).unwrap();
            let e = read_radiomap(&path, &beacons()).unwrap_err().to_string();
            assert!(e.contains(want), "{want}: {e}");
        }
    }
}
