//! Reading trajectories: the reconstruction's `trajectory.csv` and plain CSV
//! (`t,x,y` columns found by header, extra columns ignored), yupi's CSV
//! (formats v1 and v2) and yupi's JSON (one trajectory or an ensemble). Every
//! error names the file and, where there is one, the line and column.

use std::path::Path;

use serde_json::Value;

use crate::error::AnalysisError;
use crate::trajectory::Trajectory;

/// Reads every trajectory in a file: `.json` as yupi JSON, anything else as
/// CSV (plain or yupi's, told apart by the first line).
pub fn read_trajectories(path: &Path) -> Result<Vec<Trajectory>, AnalysisError> {
    let text = std::fs::read_to_string(path).map_err(|source| AnalysisError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let is_json = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_json {
        parse_yupi_json(&text, path)
    } else {
        parse_csv(&text, path).map(|t| vec![t])
    }
}

/// Parses CSV text: yupi's format if the first line is `v2,...` (or yupi v1's
/// `id,dt,dim` followed by three integers), otherwise a header naming columns
/// `t` (or `t_s`, `time`), `x` (`x_m`) and `y` (`y_m`) in any order.
pub fn parse_csv(text: &str, path: &Path) -> Result<Trajectory, AnalysisError> {
    let lines: Vec<&str> = text.lines().collect();
    let first = lines
        .first()
        .map(|l| l.trim_start_matches('\u{feff}'))
        .unwrap_or("");
    let fields = split(first);
    if fields
        .first()
        .is_some_and(|f| f.len() >= 2 && f.starts_with('v') && f[1..].parse::<u32>().is_ok())
    {
        let start = fields
            .get(1)
            .and_then(|s| s.parse::<usize>().ok())
            .ok_or_else(|| {
                parse_err(
                    path,
                    1,
                    "yupi CSV: `v2` must be followed by the row where data starts",
                )
            })?;
        return parse_yupi_csv(&lines, path, 2, start);
    }
    let second_is_ints = lines.get(1).is_some_and(|l| {
        let f = split(l);
        f.len() == 3 && f.iter().all(|v| v.parse::<u32>().is_ok_and(|m| m >= 1))
    });
    // yupi's diff-method enums start at 1, and no trajectory has dimension 0,
    // so a headerless numeric file starting at the origin is not taken for v1.
    if fields.len() == 3 && fields[2].parse::<u32>().is_ok_and(|d| d >= 1) && second_is_ints {
        return parse_yupi_csv(&lines, path, 1, 2);
    }
    parse_plain_csv(&lines, path)
}

fn split(line: &str) -> Vec<&str> {
    line.split(',').map(str::trim).collect()
}

fn parse_err(path: &Path, line: usize, message: impl Into<String>) -> AnalysisError {
    AnalysisError::Parse {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn number(path: &Path, line: usize, column: usize, field: &str) -> Result<f64, AnalysisError> {
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(parse_err(
            path,
            line,
            format!("column {column}: `{field}` is not a finite number"),
        )),
        Err(_) => Err(AnalysisError::NotANumber {
            path: path.to_path_buf(),
            line,
            column,
            value: field.to_string(),
        }),
    }
}

fn parse_plain_csv(lines: &[&str], path: &Path) -> Result<Trajectory, AnalysisError> {
    let header_line =
        lines
            .iter()
            .position(|l| !l.trim().is_empty())
            .ok_or_else(|| AnalysisError::Format {
                path: path.to_path_buf(),
                message: "the file is empty".into(),
            })?;
    let header: Vec<String> = split(lines[header_line].trim_start_matches('\u{feff}'))
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    if header.iter().all(|h| h.parse::<f64>().is_ok()) {
        return Err(parse_err(
            path,
            header_line + 1,
            "no header: the first line must name the columns, e.g. `t,x,y` (seconds, metres)",
        ));
    }
    let find = |names: &[&str]| header.iter().position(|h| names.contains(&h.as_str()));
    let (Some(ti), Some(xi), Some(yi)) = (
        find(&["t", "t_s", "time", "time_s"]),
        find(&["x", "x_m"]),
        find(&["y", "y_m"]),
    ) else {
        return Err(parse_err(
            path,
            header_line + 1,
            format!(
                "the header `{}` lacks a `t`, `x` or `y` column",
                lines[header_line].trim()
            ),
        ));
    };
    let needed = ti.max(xi).max(yi) + 1;
    let mut t_s = vec![];
    let mut xy_m = vec![];
    for (i, line) in lines.iter().enumerate().skip(header_line + 1) {
        if line.trim().is_empty() {
            continue;
        }
        let f = split(line);
        if f.len() < needed {
            return Err(parse_err(
                path,
                i + 1,
                format!("{} columns, the header has {}", f.len(), header.len()),
            ));
        }
        t_s.push(number(path, i + 1, ti + 1, f[ti])?);
        xy_m.push([
            number(path, i + 1, xi + 1, f[xi])?,
            number(path, i + 1, yi + 1, f[yi])?,
        ]);
    }
    Trajectory::new(path.display().to_string(), t_s, xy_m)
}

/// yupi's CSV: v1 is `id,dt,dim` / `method,window,accuracy` / data; v2 is
/// `v2,START` / `id,dt,dim` / `method,window,accuracy` / metadata keys /
/// metadata values / extra keys / data from row START (0-based). A data row is
/// the position's `dim` coordinates, then t, then the extras.
fn parse_yupi_csv(
    lines: &[&str],
    path: &Path,
    version: u32,
    start: usize,
) -> Result<Trajectory, AnalysisError> {
    let meta_row = if version == 1 { 0 } else { 1 };
    let meta = lines.get(meta_row).map(|l| split(l)).unwrap_or_default();
    let dim = meta.get(2).and_then(|d| d.parse::<usize>().ok()).ok_or_else(|| {
        parse_err(
            path,
            meta_row + 1,
            "yupi CSV: expected `id,dt,dim` with an integer dimension",
        )
    })?;
    if dim != 2 {
        return Err(parse_err(
            path,
            meta_row + 1,
            format!("yupi CSV of dimension {dim}; the analysis is planar (2)"),
        ));
    }
    let id = meta[0];
    let mut t_s = vec![];
    let mut xy_m = vec![];
    for (i, line) in lines.iter().enumerate().skip(start) {
        if line.trim().is_empty() {
            continue;
        }
        let f = split(line);
        if f.len() < 3 {
            return Err(parse_err(
                path,
                i + 1,
                format!("{} columns; a yupi row is `x,y,t[,extra...]`", f.len()),
            ));
        }
        xy_m.push([number(path, i + 1, 1, f[0])?, number(path, i + 1, 2, f[1])?]);
        t_s.push(number(path, i + 1, 3, f[2])?);
    }
    let name = if id.is_empty() {
        path.display().to_string()
    } else {
        format!("{} ({id})", path.display())
    };
    Trajectory::new(name, t_s, xy_m)
}

/// yupi's JSON: an object `{"axes": [[x...], [y...]], "dt": .., "t_0": ..}` or
/// with `"t": [...]` instead of `dt`, or a list of such objects (yupi's
/// `save_ensemble`).
pub fn parse_yupi_json(text: &str, path: &Path) -> Result<Vec<Trajectory>, AnalysisError> {
    let value: Value = serde_json::from_str(text).map_err(|e| {
        parse_err(
            path,
            e.line(),
            format!("column {}: {e} (JSON has no NaN or Infinity)", e.column()),
        )
    })?;
    match &value {
        Value::Array(items) => {
            if items.is_empty() {
                return Err(format_err(path, "an empty list of trajectories"));
            }
            items
                .iter()
                .enumerate()
                .map(|(i, item)| yupi_object(item, path, &format!("{}[{i}]", path.display())))
                .collect()
        }
        _ => Ok(vec![yupi_object(&value, path, &path.display().to_string())?]),
    }
}

fn format_err(path: &Path, message: impl Into<String>) -> AnalysisError {
    AnalysisError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn yupi_object(v: &Value, path: &Path, name: &str) -> Result<Trajectory, AnalysisError> {
    let obj = v
        .as_object()
        .ok_or_else(|| format_err(path, format!("{name}: expected a yupi Trajectory object")))?;
    if obj.contains_key("r_ac") {
        return Err(format_err(
            path,
            "yupi tracking data (image positions and camera motion), not a trajectory: reconstruct it first",
        ));
    }
    let axes = obj
        .get("axes")
        .and_then(Value::as_array)
        .ok_or_else(|| format_err(path, format!("{name}: no `axes` (position data)")))?;
    if axes.len() != 2 {
        return Err(format_err(
            path,
            format!("{name}: {} axes; the analysis is planar (2)", axes.len()),
        ));
    }
    let axis = |i: usize, label: &str| -> Result<Vec<f64>, AnalysisError> {
        numbers(&axes[i], path, &format!("{name}: axes[{i}] ({label})"))
    };
    let (x, y) = (axis(0, "x")?, axis(1, "y")?);
    if x.len() != y.len() {
        return Err(format_err(
            path,
            format!("{name}: {} x values but {} y values", x.len(), y.len()),
        ));
    }
    let t_s = match (obj.get("t"), obj.get("dt")) {
        (Some(t), _) if !t.is_null() => numbers(t, path, &format!("{name}: t"))?,
        (_, Some(dt)) if !dt.is_null() => {
            let dt = dt
                .as_f64()
                .ok_or_else(|| format_err(path, format!("{name}: `dt` is not a number")))?;
            let t0 = obj.get("t_0").and_then(Value::as_f64).unwrap_or(0.0);
            (0..x.len()).map(|i| t0 + i as f64 * dt).collect()
        }
        _ => return Err(format_err(path, format!("{name}: no time data (`t` or `dt`)"))),
    };
    if t_s.len() != x.len() {
        return Err(format_err(
            path,
            format!("{name}: {} times but {} positions", t_s.len(), x.len()),
        ));
    }
    let id = obj.get("id").and_then(Value::as_str).unwrap_or("");
    let label = if id.is_empty() {
        name.to_string()
    } else {
        format!("{name} ({id})")
    };
    Trajectory::new(label, t_s, x.into_iter().zip(y).map(|(x, y)| [x, y]).collect())
}

fn numbers(v: &Value, path: &Path, what: &str) -> Result<Vec<f64>, AnalysisError> {
    let arr = v
        .as_array()
        .ok_or_else(|| format_err(path, format!("{what}: expected a list of numbers")))?;
    arr.iter()
        .enumerate()
        .map(|(i, n)| {
            n.as_f64()
                .ok_or_else(|| format_err(path, format!("{what}: item {i} is `{n}`, not a number")))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("in.csv")
    }

    #[test]
    fn reconstruction_csv_with_extra_columns() {
        let text = "t,x,y,flags,quality\n0,0,0,1,0.9\n0.5,0.1,0.2,0,0.8\n\n1.0,0.2,0.1,0,0.7\n";
        let t = parse_csv(text, p()).unwrap();
        assert_eq!(t.t_s, vec![0.0, 0.5, 1.0]);
        assert_eq!(t.xy_m[1], [0.1, 0.2]);
    }

    #[test]
    fn headerless_csv_names_file_and_line() {
        let err = parse_csv("0,0,0\n1,1,1\n", p()).unwrap_err().to_string();
        assert!(err.starts_with("in.csv, line 1: no header"), "{err}");
    }

    #[test]
    fn bad_values_name_line_and_column() {
        let err = parse_csv("t,x,y\n0,0,0\n1,abc,1\n", p()).unwrap_err().to_string();
        assert_eq!(err, "in.csv, line 3, column 2: `abc` is not a number");
        let err = parse_csv("t,x,y\n0,0,0\n1,1,nan\n", p()).unwrap_err().to_string();
        assert!(
            err.contains("line 3: column 3: `nan` is not a finite number"),
            "{err}"
        );
        let err = parse_csv("t,x,y\n0,0,0\n0,1,1\n", p()).unwrap_err().to_string();
        assert!(err.contains("time does not increase"), "{err}");
    }

    /// Written by yupi 1.0.2: `CSVSerializer.save(Trajectory(x=[0,1,2.5],
    /// y=[0,0.5,1], dt=0.5, traj_id='a'), ...)` and the same with
    /// `t=[0,0.3,1.0]` and no id.
    #[test]
    fn yupi_csv_v2() {
        let text = "v2,6\r\na,0.5,2\r\n1,1,1\r\n\r\n\r\n\r\n0.0,0.0,0.0\r\n1.0,0.5,0.5\r\n2.5,1.0,1.0\r\n";
        let t = parse_csv(text, p()).unwrap();
        assert_eq!(t.t_s, vec![0.0, 0.5, 1.0]);
        assert_eq!(t.xy_m, vec![[0.0, 0.0], [1.0, 0.5], [2.5, 1.0]]);
        let text = "v2,6\n,,2\n1,1,1\n\n\n\n0.0,0.0,0.0\n1.0,0.5,0.3\n2.5,1.0,1.0\n";
        assert_eq!(parse_csv(text, p()).unwrap().t_s, vec![0.0, 0.3, 1.0]);
        let v1 = "a,0.5,2\n1,1,1\n0.0,0.0,0.0\n1.0,0.5,0.5\n";
        assert_eq!(parse_csv(v1, p()).unwrap().xy_m[1], [1.0, 0.5]);
    }

    /// Written by yupi 1.0.2: `JSONSerializer.save` and `save_ensemble` of the
    /// trajectories above.
    #[test]
    fn yupi_json_single_and_ensemble() {
        let one = r#"{"axes": [[0.0, 1.0, 2.5], [0.0, 0.5, 1.0]], "id": "a", "diff_est": {"method": 1, "window_type": 1, "accuracy": 1}, "dt": 0.5, "t_0": 0.0}"#;
        let t = parse_yupi_json(one, Path::new("a.json")).unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].t_s, vec![0.0, 0.5, 1.0]);
        let ens = r#"[{"axes": [[0.0, 1.0, 2.5], [0.0, 0.5, 1.0]], "id": "a", "diff_est": {"method": 1, "window_type": 1, "accuracy": 1}, "dt": 0.5, "t_0": 0.0}, {"axes": [[0.0, 1.0, 2.5], [0.0, 0.5, 1.0]], "id": "", "diff_est": {"method": 1, "window_type": 1, "accuracy": 1}, "t": [0.0, 0.3, 1.0]}]"#;
        let t = parse_yupi_json(ens, Path::new("e.json")).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[1].t_s, vec![0.0, 0.3, 1.0]);
        assert_eq!(t[1].name, "e.json[1]");
        let err =
            parse_yupi_json(r#"{"axes": [[0, NaN], [0, 1]], "dt": 1}"#, Path::new("n.json")).unwrap_err();
        assert!(
            err.to_string().contains("n.json, line 1") && err.to_string().contains("NaN"),
            "{err}"
        );
        let err = parse_yupi_json(r#"{"r_ac": [], "fps": 30}"#, Path::new("r.json")).unwrap_err();
        assert!(err.to_string().contains("reconstruct it first"), "{err}");
    }
}
