//! Replay: a walker that follows a recorded trajectory read from a file.
//!
//! Formats (chosen by extension: `.csv`, `.json`; otherwise by content: a
//! file whose first non-blank character is `{` or `[` is JSON, else CSV):
//!
//! - **CSV**: a header row naming at least the columns `t`, `x`, `y`
//!   (seconds, metres; any order, case-insensitive, optional double quotes,
//!   extra columns ignored), then one row per sample with as many
//!   comma-separated fields as the header. Blank lines and lines starting
//!   with `#` are skipped anywhere.
//! - **yupi Trajectory JSON** (as yupi's `JSONSerializer` writes it for
//!   `Trajectory.save(..., file_type="json")`): an object with `"axes"` (a list of
//!   per-axis coordinate lists: exactly two, x and y; a 3-D trajectory is
//!   refused, as `analyze` refuses it, since dropping an axis would replay a
//!   projection nobody asked for) and either `"t"` (a list of times) or `"dt"` with an optional
//!   `"t_0"` (default 0), giving `t_i = t_0 + i dt`. A non-null `"t"` wins
//!   over `"dt"`. Other keys (`"id"`, `"diff_est"`, `"lazy"`, ...) are
//!   ignored. Units are taken as metres and seconds.
//! - **yupi tracking data** (like `shared/data/robot-ant-track.json`): an
//!   object with `"fps"`, `"r_ac"` (`[column, row]` of the walker in each
//!   image, pixels) and `"affine_params"` (`[theta, tx, ty, scale]` of the
//!   ground between consecutive frames). The ground trajectory is rebuilt by
//!   yupi's convention, with `ppm = pixels_per_m`: `theta -> -theta`,
//!   `t = (tx, -ty) / ppm`, `p = (column, -row) / ppm`,
//!   `theta_c[k] = sum_{j<=k} theta[j]`, `c[k] = c[k-1] + R(theta_c[k])^T (-t[k])`
//!   (`c[-1] = 0`), `L[k] = R(theta_c[k])^T p[k] + c[k]`, shifted so that
//!   `L[0] = 0`; `t_k = k / fps`. The fitted scale is not used (the convention
//!   ignores it). The selection of format is by keys: `r_ac` and
//!   `affine_params` mean tracking data, `axes` a trajectory.
//!
//! Motion: simulated time `tau_i = time_scale * (t_i - t_0)` (so the replay
//! starts at simulated time 0; `time_scale` 2 plays it at half speed);
//! positions are linearly interpolated in time and placed in the arena by
//! the rigid placement `(start.x, start.y, rotation)`: the file's first point
//! lands on the start position. With `rotation_rad` unset the rotation turns
//! the track's initial direction of motion onto `start.theta`; set, it is
//! the angle of the file's x axis in the arena and `start.theta` is unused.
//! After the last sample the walker stays at its last point, not moving.
//!
//! Heading and pauses, robust to sub-millimetre tracking jitter with
//! `L = heading_lookahead_m`: a *pause* is a stretch of at least
//! `pause_min_s` during which the walker stays within `L` of where the
//! stretch began; `moving` is false during it. Elsewhere the heading at a
//! sample is the direction to the first later sample at least `L` away
//! (looking no further than the start of the next pause); where there is
//! none, and during pauses, the last heading is kept (before the first
//! motion: the first motion's heading). Headings are interpolated between
//! samples the short way round.
//!
//! Failure cases, all [`SimError::ReplayParse`] naming file, line and field
//! (for JSON the field is the top-level key, and the line that of the
//! syntax error or of the key): a value that is not a number or not finite,
//! a coordinate beyond `MAX_COORDINATE_M` (a unit error: pixels or
//! micrometres read as metres),
//! time not strictly increasing, a missing column or key, a row with the
//! wrong number of fields, axes of different lengths, an empty file, fewer
//! than 2 samples, malformed JSON. An unreadable file is [`SimError::Io`].
//! Bad parameters are [`SimError::InvalidParameter`] (`walker.time_scale`,
//! ...).

use super::{is_later, WalkerModel, WalkerState};
use crate::error::SimError;
use crate::validate::positive;
use config::limits;
use geometry::{wrap_angle, Pose2, Vec2};
use std::path::{Path, PathBuf};

/// Parameters of the replay walker (scenario `[walker]`, `model = "replay"`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayParams {
    /// The trajectory file (CSV, yupi Trajectory JSON or yupi tracking data).
    /// A relative path is taken from the working directory; the scenario
    /// loader resolves it against the scenario file's folder first.
    pub path: PathBuf,
    /// Simulated seconds per file second (2.0 plays at half speed).
    pub time_scale: f64,
    /// Distance ahead that defines the heading, and radius of a pause,
    /// metres.
    pub heading_lookahead_m: f64,
    /// Shortest stay within `heading_lookahead_m` that counts as a pause,
    /// file seconds.
    pub pause_min_s: f64,
    /// Image scale of yupi tracking data, pixels per metre (unused for the
    /// other formats).
    pub pixels_per_m: f64,
    /// Angle of the file's x axis in the arena, radians; unset: turn the
    /// initial direction of motion onto the start heading.
    pub rotation_rad: Option<f64>,
}

impl Default for ReplayParams {
    fn default() -> Self {
        Self {
            path: PathBuf::new(),
            time_scale: 1.0,
            heading_lookahead_m: 0.003,
            pause_min_s: 0.5,
            pixels_per_m: 6300.0,
            rotation_rad: None,
        }
    }
}

impl ReplayParams {
    /// Checks the parameters (the file itself is read by
    /// [`ReplayWalker::new`]).
    pub fn validate(&self) -> Result<(), SimError> {
        if self.path.as_os_str().is_empty() {
            return Err(SimError::invalid(
                "walker.path",
                "a replay needs the path of a trajectory file",
            ));
        }
        self.validate_motion()?;
        positive("walker.pixels_per_m", self.pixels_per_m)
    }

    fn validate_motion(&self) -> Result<(), SimError> {
        positive("walker.time_scale", self.time_scale)?;
        positive("walker.heading_lookahead_m", self.heading_lookahead_m)?;
        positive("walker.pause_min_s", self.pause_min_s)?;
        match self.rotation_rad {
            Some(r) if !r.is_finite() => Err(SimError::invalid(
                "walker.rotation_rad",
                format!("must be finite, got {r}"),
            )),
            _ => Ok(()),
        }
    }
}

/// The largest coordinate a replay accepts, metres: the robot follows a
/// walker over a floor of many square metres, not kilometres; a larger
/// number is a unit error (pixels, micrometres) or damage, and would make a
/// run whose walker leaves every floor at once.
pub const MAX_COORDINATE_M: f64 = 1000.0;

const COORDINATE_WHY: &str = "beyond 1000 m from the origin: coordinates are metres on a floor \
                              (pixels or micrometres taken as metres?)";

fn plausible_coordinate(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_COORDINATE_M
}

/// A trajectory as read from a file: at least two samples, times finite and
/// strictly increasing (seconds), points finite (metres, the file's frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    times_s: Vec<f64>,
    points: Vec<Vec2>,
    camera: Option<Vec<Vec2>>,
}

impl Track {
    /// Sample times, seconds, as in the file.
    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    /// Sample positions, metres, in the file's frame (tracking data: origin
    /// at the walker's first position).
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// For yupi tracking data, the camera's trajectory rebuilt with the
    /// walker's (same frame and origin); `None` for the other formats.
    pub fn camera_points(&self) -> Option<&[Vec2]> {
        self.camera.as_deref()
    }
}

/// Reads a trajectory file; `pixels_per_m` is the image scale used for yupi
/// tracking data.
pub fn load_track(path: &Path, pixels_per_m: f64) -> Result<Track, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_track(&text, path, pixels_per_m)
}

/// Parses the text of a trajectory file; `path` selects the format by its
/// extension and names the file in errors.
fn parse_track(text: &str, path: &Path, pixels_per_m: f64) -> Result<Track, SimError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let json = match ext.as_deref() {
        Some("csv") => false,
        Some("json") => true,
        _ => text.trim_start().starts_with(['{', '[']),
    };
    if json {
        parse_json(text, path, pixels_per_m)
    } else {
        parse_csv(text, path)
    }
}

fn parse_error(path: &Path, line: usize, field: &str, message: impl Into<String>) -> SimError {
    SimError::ReplayParse {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message: message.into(),
    }
}

/// A row's fields, split on the commas outside double quotes: a
/// reconstruction's `trajectory.csv` quotes a doubtful frame's reason when it
/// holds a comma, and that is still one field.
fn split_row(row: &str) -> Vec<&str> {
    let mut fields = Vec::new();
    let (mut start, mut quoted) = (0, false);
    for (i, c) in row.char_indices() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => {
                fields.push(&row[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    fields.push(&row[start..]);
    fields
}

fn parse_csv(text: &str, path: &Path) -> Result<Track, SimError> {
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
    let last_line = text.lines().count().max(1);
    let (header_line, header) = rows.next().ok_or_else(|| {
        parse_error(
            path,
            last_line,
            "header",
            "no header row: the file is empty (expected columns t, x, y)",
        )
    })?;
    let names: Vec<String> = header
        .split(',')
        .map(|n| n.trim().trim_matches('"').trim().to_ascii_lowercase())
        .collect();
    let mut columns = [0usize; 3];
    for (slot, wanted) in columns.iter_mut().zip(["t", "x", "y"]) {
        let mut found = names.iter().enumerate().filter(|(_, n)| *n == wanted);
        *slot = match (found.next(), found.next()) {
            (Some((i, _)), None) => i,
            (Some((i, _)), Some((j, _))) => {
                return Err(parse_error(
                    path,
                    header_line,
                    wanted,
                    format!(
                        "column `{wanted}` appears twice (columns {} and {})",
                        i + 1,
                        j + 1
                    ),
                ))
            }
            (None, _) => {
                return Err(parse_error(
                    path,
                    header_line,
                    wanted,
                    format!("missing column `{wanted}` (the header has: {})", names.join(", ")),
                ))
            }
        };
    }
    let mut times_s = Vec::new();
    let mut points = Vec::new();
    for (line, row) in rows {
        let fields = split_row(row);
        if fields.len() != names.len() {
            let field = names.get(fields.len()).map_or("columns", String::as_str);
            return Err(parse_error(
                path,
                line,
                field,
                format!("the row has {} fields, the header {}", fields.len(), names.len()),
            ));
        }
        let mut value = [0.0; 3];
        for ((v, &c), name) in value.iter_mut().zip(&columns).zip(["t", "x", "y"]) {
            let raw = fields[c].trim().trim_matches('"').trim();
            *v = match raw.parse::<f64>() {
                Ok(x) if x.is_finite() => x,
                Ok(_) => {
                    return Err(parse_error(
                        path,
                        line,
                        name,
                        format!("`{raw}` is not a finite number"),
                    ))
                }
                Err(_) => return Err(parse_error(path, line, name, format!("`{raw}` is not a number"))),
            };
        }
        let [t, x, y] = value;
        for (v, name) in [(x, "x"), (y, "y")] {
            if !plausible_coordinate(v) {
                return Err(parse_error(
                    path,
                    line,
                    name,
                    format!("{}: {COORDINATE_WHY}", limits::number(v)),
                ));
            }
        }
        if let Some(&prev) = times_s.last() {
            if t <= prev {
                return Err(parse_error(
                    path,
                    line,
                    "t",
                    format!("time {t} s is not after the previous row's {prev} s"),
                ));
            }
        }
        times_s.push(t);
        points.push(Vec2::new(x, y));
    }
    if times_s.len() < 2 {
        return Err(parse_error(
            path,
            last_line,
            "rows",
            format!("{} data row(s): a trajectory needs at least 2", times_s.len()),
        ));
    }
    Ok(Track {
        times_s,
        points,
        camera: None,
    })
}

/// yupi's `Trajectory` JSON, as far as the replay needs it.
#[derive(serde::Deserialize)]
struct YupiTrajectory {
    axes: Vec<Vec<f64>>,
    #[serde(default)]
    t: Option<Vec<f64>>,
    #[serde(default)]
    dt: Option<f64>,
    #[serde(default)]
    t_0: Option<f64>,
}

/// yupi's raw tracking output.
#[derive(serde::Deserialize)]
struct YupiTracking {
    fps: f64,
    r_ac: Vec<Vec<f64>>,
    affine_params: Vec<Vec<f64>>,
}

/// The top-level keys of a JSON object and their byte offsets. A small
/// scanner, so that errors found after parsing can name a line.
struct JsonKeys<'a> {
    text: &'a str,
    keys: Vec<(String, usize)>,
}

impl<'a> JsonKeys<'a> {
    fn scan(text: &'a str) -> Self {
        let b = text.as_bytes();
        let mut keys = Vec::new();
        let (mut depth, mut expect_key, mut i) = (0usize, false, 0usize);
        while i < b.len() {
            match b[i] {
                b'"' => {
                    let start = i;
                    i += 1;
                    while i < b.len() && b[i] != b'"' {
                        i += if b[i] == b'\\' { 2 } else { 1 };
                    }
                    if depth == 1 && expect_key {
                        let key = text.get(start + 1..i.min(b.len())).unwrap_or_default();
                        keys.push((key.to_string(), start));
                        expect_key = false;
                    }
                }
                b'{' => {
                    depth += 1;
                    expect_key = depth == 1;
                }
                b'[' => depth += 1,
                b'}' | b']' => depth = depth.saturating_sub(1),
                b',' if depth == 1 => expect_key = true,
                _ => {}
            }
            i += 1;
        }
        Self { text, keys }
    }

    fn has(&self, key: &str) -> bool {
        self.keys.iter().any(|(k, _)| k == key)
    }

    fn line_of_offset(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        1 + self.text.as_bytes()[..end]
            .iter()
            .filter(|&&c| c == b'\n')
            .count()
    }

    /// The line of `key` (line 1 if it is absent).
    fn line_of(&self, key: &str) -> usize {
        self.keys
            .iter()
            .find(|(k, _)| k == key)
            .map_or(1, |&(_, o)| self.line_of_offset(o))
    }

    /// The top-level key whose value holds `(line, column)`.
    fn key_at(&self, line: usize, column: usize) -> Option<&str> {
        let line_start: usize = self
            .text
            .split_inclusive('\n')
            .take(line.saturating_sub(1))
            .map(str::len)
            .sum();
        let offset = line_start + column.saturating_sub(1);
        self.keys
            .iter()
            .rev()
            .find(|&&(_, o)| o <= offset)
            .map(|(k, _)| k.as_str())
    }
}

fn json_error(path: &Path, keys: &JsonKeys, err: serde_json::Error) -> SimError {
    let (line, column) = (err.line(), err.column());
    let full = err.to_string();
    let message = full
        .strip_suffix(&format!(" at line {line} column {column}"))
        .unwrap_or(&full)
        .to_string();
    let missing = message
        .strip_prefix("missing field `")
        .and_then(|m| m.strip_suffix('`'));
    let field = missing
        .or_else(|| keys.key_at(line, column))
        .unwrap_or("json")
        .to_string();
    parse_error(path, line.max(1), &field, message)
}

fn parse_json(text: &str, path: &Path, pixels_per_m: f64) -> Result<Track, SimError> {
    let keys = JsonKeys::scan(text);
    if !text.trim_start().starts_with('{') {
        let line = keys.line_of_offset(text.len() - text.trim_start().len());
        return Err(parse_error(
            path,
            line,
            "json",
            "expected one JSON object (a yupi Trajectory or yupi tracking data)",
        ));
    }
    if keys.has("r_ac") && keys.has("affine_params") {
        let raw: YupiTracking = serde_json::from_str(text).map_err(|e| json_error(path, &keys, e))?;
        tracking_track(&raw, path, &keys, pixels_per_m)
    } else if keys.has("axes") {
        let raw: YupiTrajectory = serde_json::from_str(text).map_err(|e| json_error(path, &keys, e))?;
        trajectory_track(raw, path, &keys)
    } else {
        // Let a syntax error speak first; otherwise the keys are wrong.
        serde_json::from_str::<serde_json::Value>(text).map_err(|e| json_error(path, &keys, e))?;
        Err(parse_error(
            path,
            1,
            "axes",
            "neither a yupi Trajectory (key `axes`) nor yupi tracking data (keys `r_ac`, `affine_params`)",
        ))
    }
}

fn trajectory_track(raw: YupiTrajectory, path: &Path, keys: &JsonKeys) -> Result<Track, SimError> {
    let axes_line = keys.line_of("axes");
    let axes_err = |message: String| parse_error(path, axes_line, "axes", message);
    if raw.axes.len() != 2 {
        return Err(axes_err(format!(
            "{} axis/axes: a walker on the floor has exactly two, x and y (a 3-D trajectory is not replayed)",
            raw.axes.len()
        )));
    }
    let n = raw.axes[0].len();
    if let Some((i, a)) = raw.axes.iter().enumerate().find(|(_, a)| a.len() != n) {
        return Err(axes_err(format!(
            "axis {i} has {} values, axis 0 has {n}",
            a.len()
        )));
    }
    if n < 2 {
        return Err(axes_err(format!("{n} point(s): a trajectory needs at least 2")));
    }
    for (axis, name) in raw.axes.iter().zip(["x", "y"]) {
        if let Some((i, &v)) = axis.iter().enumerate().find(|(_, v)| !plausible_coordinate(**v)) {
            return Err(axes_err(format!(
                "{name}[{i}] = {}: {}",
                limits::number(v),
                COORDINATE_WHY
            )));
        }
    }
    let points = raw.axes[0]
        .iter()
        .zip(&raw.axes[1])
        .map(|(&x, &y)| Vec2::new(x, y))
        .collect();
    let (times_s, time_key) = match (raw.t, raw.dt) {
        (Some(t), _) => {
            if t.len() != n {
                return Err(parse_error(
                    path,
                    keys.line_of("t"),
                    "t",
                    format!("{} times for {n} points", t.len()),
                ));
            }
            (t, "t")
        }
        (None, Some(dt)) => {
            let t_0 = raw.t_0.unwrap_or(0.0);
            if !(dt.is_finite() && dt > 0.0) {
                return Err(parse_error(
                    path,
                    keys.line_of("dt"),
                    "dt",
                    format!("must be a positive finite number, got {dt}"),
                ));
            }
            ((0..n).map(|i| t_0 + i as f64 * dt).collect(), "dt")
        }
        (None, None) => {
            return Err(parse_error(
                path,
                1,
                "t",
                "no time data: expected `t` (a list of times) or `dt`",
            ))
        }
    };
    for (i, w) in times_s.windows(2).enumerate() {
        let increasing = w[0].is_finite() && w[1].is_finite() && w[1] > w[0];
        if !increasing {
            return Err(parse_error(
                path,
                keys.line_of(time_key),
                time_key,
                format!("time t[{}] = {} is not after t[{i}] = {}", i + 1, w[1], w[0]),
            ));
        }
    }
    Ok(Track {
        times_s,
        points,
        camera: None,
    })
}

/// The ant and camera trajectories rebuilt from yupi tracking data (metres,
/// origin at the ant's first position).
struct Reconstruction {
    walker: Vec<Vec2>,
    camera: Vec<Vec2>,
}

/// `r_ac` rows are `[column, row]` (pixels), `affine_params` rows
/// `[theta, tx, ty, scale]` (radians, pixels, ratio).
fn reconstruct(r_ac: &[[f64; 2]], affine_params: &[[f64; 4]], ppm: f64) -> Reconstruction {
    let mut theta_c = 0.0;
    let mut c = Vec2::ZERO;
    let mut walker = Vec::with_capacity(r_ac.len());
    let mut camera = Vec::with_capacity(r_ac.len());
    for (&[column, row], &[theta, tx, ty, _scale]) in r_ac.iter().zip(affine_params) {
        theta_c += -theta;
        let t = Vec2::new(tx / ppm, -ty / ppm);
        // R(theta)^T = R(-theta).
        c += (-t).rotated(-theta_c);
        let local = Vec2::new(column / ppm, -row / ppm);
        walker.push(local.rotated(-theta_c) + c);
        camera.push(c);
    }
    let origin = walker.first().copied().unwrap_or(Vec2::ZERO);
    for q in walker.iter_mut().chain(camera.iter_mut()) {
        *q -= origin;
    }
    Reconstruction { walker, camera }
}

/// Rows of exactly `W` numbers (`layout` names them in the error).
fn fixed_rows<const W: usize>(
    rows: &[Vec<f64>],
    key: &str,
    layout: &str,
    path: &Path,
    keys: &JsonKeys,
) -> Result<Vec<[f64; W]>, SimError> {
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            <[f64; W]>::try_from(r.as_slice()).map_err(|_| {
                parse_error(
                    path,
                    keys.line_of(key),
                    key,
                    format!("{key}[{i}] has {} values, expected {layout}", r.len()),
                )
            })
        })
        .collect()
}

fn tracking_track(
    raw: &YupiTracking,
    path: &Path,
    keys: &JsonKeys,
    pixels_per_m: f64,
) -> Result<Track, SimError> {
    if !(raw.fps.is_finite() && raw.fps > 0.0) {
        return Err(parse_error(
            path,
            keys.line_of("fps"),
            "fps",
            format!("must be a positive finite number, got {}", raw.fps),
        ));
    }
    let n = raw.r_ac.len();
    if raw.affine_params.len() != n {
        return Err(parse_error(
            path,
            keys.line_of("affine_params"),
            "affine_params",
            format!("{} rows for {n} positions in `r_ac`", raw.affine_params.len()),
        ));
    }
    let r_ac: Vec<[f64; 2]> = fixed_rows(&raw.r_ac, "r_ac", "[column, row]", path, keys)?;
    let affine: Vec<[f64; 4]> = fixed_rows(
        &raw.affine_params,
        "affine_params",
        "[theta, tx, ty, scale]",
        path,
        keys,
    )?;
    if n < 2 {
        return Err(parse_error(
            path,
            keys.line_of("r_ac"),
            "r_ac",
            format!("{n} position(s): a trajectory needs at least 2"),
        ));
    }
    let Reconstruction { walker, camera } = reconstruct(&r_ac, &affine, pixels_per_m);
    if let Some(i) = walker.iter().position(|p| !p.is_finite()) {
        return Err(parse_error(
            path,
            keys.line_of("affine_params"),
            "affine_params",
            format!("the reconstruction overflows at frame {i}"),
        ));
    }
    if let Some(i) = walker
        .iter()
        .position(|p| !plausible_coordinate(p.x) || !plausible_coordinate(p.y))
    {
        return Err(parse_error(
            path,
            keys.line_of("r_ac"),
            "r_ac",
            format!(
                "frame {i} rebuilds the walker at ({}, {}) m, {COORDINATE_WHY}",
                limits::number(walker[i].x),
                limits::number(walker[i].y)
            ),
        ));
    }
    let times_s = (0..n).map(|k| k as f64 / raw.fps).collect();
    Ok(Track {
        times_s,
        points: walker,
        camera: Some(camera),
    })
}

/// Whether the walker moves on the segment after each sample, and its
/// heading there (file frame, radians), by the rules in the module comment.
fn motion(times_s: &[f64], points: &[Vec2], lookahead_m: f64, pause_min_s: f64) -> (Vec<bool>, Vec<f64>) {
    let n = points.len();
    let mut moving = vec![true; n];
    let mut i = 0;
    while i < n {
        let mut k = i;
        while k + 1 < n && points[k + 1].distance(points[i]) < lookahead_m {
            k += 1;
        }
        if times_s[k] - times_s[i] >= pause_min_s {
            moving[i..k].iter_mut().for_each(|m| *m = false);
            if k + 1 == n {
                moving[k] = false;
            }
            // pause_min_s > 0 and strictly increasing times make k > i.
            i = k.max(i + 1);
        } else {
            i += 1;
        }
    }
    // Nothing follows the last sample.
    if let Some(last) = moving.last_mut() {
        *last = false;
    }
    let direction: Vec<Option<f64>> = (0..n)
        .map(|i| {
            if !moving[i] {
                return None;
            }
            for j in i + 1..n {
                let d = points[j] - points[i];
                if d.norm() >= lookahead_m {
                    return Some(d.angle());
                }
                if !moving[j] {
                    break;
                }
            }
            None
        })
        .collect();
    let mut heading = direction.iter().flatten().next().copied().unwrap_or(0.0);
    let headings = direction
        .iter()
        .map(|d| {
            if let Some(h) = d {
                heading = *h;
            }
            heading
        })
        .collect();
    (moving, headings)
}

/// A walker replaying a recorded trajectory.
#[derive(Debug, Clone)]
pub struct ReplayWalker {
    /// One state per file sample, in the arena, stamped with simulated time.
    samples: Vec<WalkerState>,
    /// Index of the last sample not after `now_s`.
    cursor: usize,
    now_s: f64,
}

impl ReplayWalker {
    /// Reads `params.path` and places it at `start`.
    pub fn new(params: &ReplayParams, start: Pose2) -> Result<Self, SimError> {
        params.validate()?;
        let track = load_track(&params.path, params.pixels_per_m)?;
        Self::from_track(&track, params, start)
    }

    /// Replays `track` (`params.path` and `params.pixels_per_m` are unused).
    pub fn from_track(track: &Track, params: &ReplayParams, start: Pose2) -> Result<Self, SimError> {
        params.validate_motion()?;
        crate::validate::finite_pose("start.walker_x_m", start)?;
        let (moving, headings) = motion(
            &track.times_s,
            &track.points,
            params.heading_lookahead_m,
            params.pause_min_s,
        );
        let rotation = params.rotation_rad.unwrap_or(start.theta - headings[0]);
        let placement = Pose2::new(start.x, start.y, rotation);
        let (t0, p0) = (track.times_s[0], track.points[0]);
        let samples = track
            .times_s
            .iter()
            .zip(&track.points)
            .zip(moving.iter().zip(&headings))
            .map(|((&t, &p), (&m, &h))| WalkerState {
                time_s: params.time_scale * (t - t0),
                position: placement.transform_point(p - p0),
                heading_rad: wrap_angle(h + placement.theta),
                moving: m,
            })
            .collect();
        Ok(Self {
            samples,
            cursor: 0,
            now_s: 0.0,
        })
    }

    /// Simulated time of the last sample, seconds: the replay's duration.
    pub fn duration_s(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.time_s)
    }
}

impl WalkerModel for ReplayWalker {
    fn state(&self) -> WalkerState {
        let a = self.samples[self.cursor];
        let Some(&b) = self.samples.get(self.cursor + 1) else {
            return WalkerState {
                time_s: self.now_s,
                moving: false,
                ..a
            };
        };
        let f = (self.now_s - a.time_s) / (b.time_s - a.time_s);
        WalkerState {
            time_s: self.now_s,
            position: a.position + (b.position - a.position) * f,
            heading_rad: wrap_angle(a.heading_rad + wrap_angle(b.heading_rad - a.heading_rad) * f),
            moving: a.moving,
        }
    }

    fn advance_to(&mut self, time_s: f64) {
        if !is_later(time_s, self.now_s) {
            return;
        }
        while self
            .samples
            .get(self.cursor + 1)
            .is_some_and(|s| s.time_s <= time_s)
        {
            self.cursor += 1;
        }
        self.now_s = time_s;
    }
}

#[cfg(test)]
mod tests;
