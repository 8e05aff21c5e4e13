//! Publication plots, each written as PNG and SVG (`STEM.png`, `STEM.svg`)
//! with `plotters` and the embedded DejaVu Sans font: trajectories (several
//! on one plot), MSD on log-log axes with the fit and regime, local slopes,
//! the turn-angle histogram (linear and polar), speed and step-length
//! distributions.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::circular::{von_mises_density, wrapped_normal_density, TurnModels};
use crate::error::AnalysisError;
use crate::gamma::{GammaEstimate, LocalSlope};
use crate::msd::MsdCurve;
use crate::report::{Distribution, Report};
use crate::trajectory::Trajectory;
use crate::turns::Histogram;

const SIZE: (u32, u32) = (1000, 750);
const FONT: &str = "sans-serif";
/// Tableau 10: distinguishable, and readable in grey print.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Points drawn per track at most: more cannot be seen at this size.
const MAX_TRACK_POINTS: usize = 20_000;

/// The `i`-th series' colour. The first series is usually the reference
/// (the truth, the generated track), so past ten series the cycle skips its
/// colour rather than give another series the same.
fn color(i: usize) -> RGBColor {
    match i {
        i if i < PALETTE.len() => PALETTE[i],
        i => PALETTE[1 + (i - PALETTE.len()) % (PALETTE.len() - 1)],
    }
}

fn ensure_font() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The font is compiled in; failing to parse it is a build defect that
        // the plot tests catch, so ignoring the result here is safe.
        let _ = register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        );
    });
}

type DrawResult = Result<(), String>;

fn s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A figure drawable on any backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult;
    fn size(&self) -> (u32, u32) {
        SIZE
    }
}

/// Writes `stem.png` and `stem.svg`; returns their paths.
fn render(stem: &Path, fig: &impl Figure) -> Result<Vec<PathBuf>, AnalysisError> {
    ensure_font();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let fail = |path: &Path, message: String| AnalysisError::Plot {
        path: path.to_path_buf(),
        message,
    };
    // Drawn under a temporary name, renamed into place: a plot is never
    // seen half-written, and never written through a symbolic link.
    let (png_tmp, svg_tmp) = (temporary(&png), temporary(&svg));
    let drawn = (|| {
        {
            let root = BitMapBackend::new(&png_tmp, fig.size()).into_drawing_area();
            fig.draw(&root).map_err(|m| fail(&png, m))?;
            root.present().map_err(|e| fail(&png, e.to_string()))?;
        }
        {
            let root = SVGBackend::new(&svg_tmp, fig.size()).into_drawing_area();
            fig.draw(&root).map_err(|m| fail(&svg, m))?;
            root.present().map_err(|e| fail(&svg, e.to_string()))?;
        }
        for (from, to) in [(&png_tmp, &png), (&svg_tmp, &svg)] {
            if std::fs::symlink_metadata(to).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(fail(
                    to,
                    "is a symbolic link; plots are never written through one".to_string(),
                ));
            }
            std::fs::rename(from, to).map_err(|e| fail(to, e.to_string()))?;
        }
        Ok(())
    })();
    if drawn.is_err() {
        let _ = std::fs::remove_file(&png_tmp);
        let _ = std::fs::remove_file(&svg_tmp);
    }
    drawn.map(|()| vec![png, svg])
}

/// A hidden name beside `path` with its extension (the backends choose the
/// format by it), this process's own.
fn temporary(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| e.to_string_lossy().into_owned());
    path.with_file_name(format!(".{stem}.walkertrack-{}.tmp.{ext}", std::process::id()))
}

fn caption_style() -> TextStyle<'static> {
    (FONT, 30).into_font().into()
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

struct Tracks<'a> {
    title: &'a str,
    tracks: &'a [(&'a str, &'a [[f64; 2]])],
}

impl Figure for Tracks<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(s)?;
        let all = || self.tracks.iter().flat_map(|(_, xy)| xy.iter());
        let (x0, x1) = bounds(all().map(|p| p[0]));
        let (y0, y1) = bounds(all().map(|p| p[1]));
        // Equal scales on both axes: the plot area is about 850 x 740 px.
        let aspect = 850.0 / 740.0;
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let half_h = ((y1 - y0).max((x1 - x0) / aspect).max(1e-6) / 2.0) * 1.08;
        let half_w = half_h * aspect;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, caption_style())
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(cx - half_w..cx + half_w, cy - half_h..cy + half_h)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FONT, 20))
            .axis_desc_style((FONT, 24))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(s)?;
        for (i, (label, xy)) in self.tracks.iter().enumerate() {
            let c = color(i);
            let step = xy.len().div_ceil(MAX_TRACK_POINTS).max(1);
            let pts = xy.iter().step_by(step).chain(xy.last()).map(|p| (p[0], p[1]));
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(s)?
                .label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 25, y)], c.stroke_width(3)));
            if let Some(p) = xy.first() {
                chart
                    .draw_series([Circle::new((p[0], p[1]), 6, c.filled())])
                    .map_err(s)?;
            }
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 20))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(s)?;
        Ok(())
    }
}

/// Several tracks on one plot with equal axis scales; a dot marks each start.
pub fn trajectories(
    stem: &Path,
    title: &str,
    tracks: &[(&str, &[[f64; 2]])],
) -> Result<Vec<PathBuf>, AnalysisError> {
    render(stem, &Tracks { title, tracks })
}

struct Msd<'a> {
    curves: &'a [(&'a str, &'a MsdCurve)],
    fit: Option<&'a GammaEstimate>,
}

impl Figure for Msd<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(s)?;
        let pos = |c: &MsdCurve| {
            c.lag_s
                .iter()
                .zip(&c.mean)
                .filter(|(l, m)| **l > 0.0 && **m > 0.0)
                .map(|(l, m)| (*l, *m))
                .collect::<Vec<_>>()
        };
        let curves: Vec<(&str, Vec<(f64, f64)>)> = self.curves.iter().map(|(l, c)| (*l, pos(c))).collect();
        let (x0, x1) = bounds(curves.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)));
        let (y0, y1) = bounds(curves.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)));
        if !(x0 < x1 && y0 < y1) {
            return Err("no positive MSD values to draw".into());
        }
        let mut chart = ChartBuilder::on(root)
            .caption("Mean squared displacement", caption_style())
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(95)
            .build_cartesian_2d((x0 / 1.3..x1 * 1.3).log_scale(), (y0 / 2.0..y1 * 2.0).log_scale())
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("lag (s)")
            .y_desc("MSD (m²)")
            .label_style((FONT, 20))
            .axis_desc_style((FONT, 24))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .x_label_formatter(&|v| format!("{v}"))
            .draw()
            .map_err(s)?;
        let single = self.curves.len() == 1;
        if single {
            // The ensemble's spread, mean +- std (clipped where it goes below 0).
            let c = self.curves[0].1;
            let upper: Vec<(f64, f64)> = c
                .lag_s
                .iter()
                .zip(c.mean.iter().zip(&c.std))
                .filter(|(l, (m, _))| **l > 0.0 && **m > 0.0)
                .map(|(l, (m, sd))| (*l, m + sd))
                .collect();
            let lower = c
                .lag_s
                .iter()
                .zip(c.mean.iter().zip(&c.std))
                .filter(|(l, (m, _))| **l > 0.0 && **m > 0.0)
                .map(|(l, (m, sd))| (*l, (m - sd).max(m / 100.0)));
            let band: Vec<(f64, f64)> = upper
                .iter()
                .copied()
                .chain(lower.collect::<Vec<_>>().into_iter().rev())
                .collect();
            if c.std.iter().any(|&v| v > 0.0) {
                chart
                    .draw_series([Polygon::new(band, color(0).mix(0.2).filled())])
                    .map_err(s)?
                    .label("mean ± std over the ensemble")
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 25, y + 6)], color(0).mix(0.2).filled())
                    });
            }
        }
        for (i, (label, pts)) in curves.iter().enumerate() {
            let c = color(i);
            chart
                .draw_series(LineSeries::new(
                    pts.iter().copied(),
                    c.stroke_width(if single { 3 } else { 2 }),
                ))
                .map_err(s)?
                .label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 25, y)], c.stroke_width(3)));
        }
        if let Some(fit) = self.fit {
            let [a, b] = fit.lag_range_s;
            let line = (0..=20)
                .map(|k| a * (b / a).powf(k as f64 / 20.0))
                .map(|t| (t, fit.prefactor * t.powf(fit.gamma)));
            let label = format!(
                "fit {:.3} s – {:.3} s: γ = {:.3} ± {:.3} ({})",
                a,
                b,
                fit.gamma,
                fit.gamma_stderr,
                fit.regime.label()
            );
            chart
                .draw_series(LineSeries::new(line, BLACK.stroke_width(3)))
                .map_err(s)?
                .label(label)
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 25, y)], BLACK.stroke_width(3)));
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 20))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(s)?;
        Ok(())
    }
}

/// MSD curves on log-log axes (many runs on one plot, or one with its
/// ensemble band), with the gamma fit line and regime if given.
pub fn msd(
    stem: &Path,
    curves: &[(&str, &MsdCurve)],
    fit: Option<&GammaEstimate>,
) -> Result<Vec<PathBuf>, AnalysisError> {
    render(stem, &Msd { curves, fit })
}

struct Slope<'a>(&'a LocalSlope, Option<[f64; 2]>);

impl Figure for Slope<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(s)?;
        let ls = self.0;
        let (x0, x1) = bounds(ls.lag_s.iter().copied());
        let (g0, g1) = bounds(ls.gamma.iter().copied());
        if x0.partial_cmp(&x1) != Some(std::cmp::Ordering::Less) {
            return Err("too few lags for local slopes".into());
        }
        // Always show 0..2.2 (both reference lines), never more than -1..4.
        let (lo, hi) = (g0.clamp(-1.0, 0.0), g1.clamp(2.2, 4.0));
        let mut chart = ChartBuilder::on(root)
            .caption("Local slope of the MSD", caption_style())
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d((x0 / 1.2..x1 * 1.2).log_scale(), lo..hi)
            .map_err(s)?;
        chart
            .configure_mesh()
            .x_desc("lag (s)")
            .y_desc("γ(t) = d ln MSD / d ln t")
            .label_style((FONT, 20))
            .axis_desc_style((FONT, 24))
            .x_label_formatter(&|v| format!("{v}"))
            .draw()
            .map_err(s)?;
        if let Some([a, b]) = self.1 {
            chart
                .draw_series([Rectangle::new(
                    [(a, lo), (b, hi)],
                    RGBColor(200, 200, 200).mix(0.35).filled(),
                )])
                .map_err(s)?
                .label("gamma fit range")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 25, y + 6)], RGBColor(200, 200, 200).filled())
                });
        }
        for (g, name) in [(2.0, "ballistic (2)"), (1.0, "normal (1)")] {
            chart
                .draw_series(DashedLineSeries::new(
                    [(x0 / 1.2, g), (x1 * 1.2, g)],
                    10,
                    6,
                    BLACK.stroke_width(1),
                ))
                .map_err(s)?;
            chart
                .draw_series([Text::new(name, (x0 * 1.05, g + 0.03 * (hi - lo)), (FONT, 18))])
                .map_err(s)?;
        }
        let pts = ls
            .lag_s
            .iter()
            .copied()
            .zip(ls.gamma.iter().map(|g| g.clamp(lo, hi)));
        chart
            .draw_series(LineSeries::new(pts.clone(), color(0).stroke_width(3)))
            .map_err(s)?
            .label("local slope")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 25, y)], color(0).stroke_width(3)));
        chart
            .draw_series(pts.map(|p| Circle::new(p, 3, color(0).filled())))
            .map_err(s)?;
        chart
            .configure_series_labels()
            .label_font((FONT, 20))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(s)?;
        Ok(())
    }
}

/// Local slopes gamma(t) on a log lag axis, with the lines gamma = 1 and 2
/// and the fit range shaded.
pub fn local_slope(
    stem: &Path,
    slope: &LocalSlope,
    fit_range_s: Option<[f64; 2]>,
) -> Result<Vec<PathBuf>, AnalysisError> {
    render(stem, &Slope(slope, fit_range_s))
}

struct Bars<'a> {
    title: &'a str,
    x_desc: &'a str,
    hist: &'a Histogram,
    radians: bool,
    /// Model densities drawn over the bars, with their legends.
    curves: Vec<(String, Vec<(f64, f64)>)>,
}

impl Figure for Bars<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(s)?;
        let h = self.hist;
        let (x0, x1) = (h.bin_edges[0], h.bin_edges[h.bin_edges.len() - 1]);
        let curve_max = self
            .curves
            .iter()
            .flat_map(|(_, c)| c.iter().map(|p| p.1))
            .fold(0.0, f64::max);
        let ymax = h.density.iter().cloned().fold(curve_max, f64::max).max(1e-12) * 1.1;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, caption_style())
            .margin(20)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, 0.0..ymax)
            .map_err(s)?;
        let radians = self.radians;
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(self.x_desc)
            .y_desc("density")
            .label_style((FONT, 20))
            .axis_desc_style((FONT, 24));
        if radians {
            mesh.x_labels(9).x_label_formatter(&|v| format!("{:.2}", v));
        }
        mesh.draw().map_err(s)?;
        chart
            .draw_series(
                h.bin_edges
                    .windows(2)
                    .zip(&h.density)
                    .map(|(e, &d)| Rectangle::new([(e[0], 0.0), (e[1], d)], color(0).mix(0.75).filled())),
            )
            .map_err(s)?;
        chart
            .draw_series(
                h.bin_edges
                    .windows(2)
                    .zip(&h.density)
                    .map(|(e, &d)| Rectangle::new([(e[0], 0.0), (e[1], d)], BLACK.mix(0.6).stroke_width(1))),
            )
            .map_err(s)?;
        for (k, (label, points)) in self.curves.iter().enumerate() {
            let style = color(k + 1).stroke_width(3);
            chart
                .draw_series(LineSeries::new(points.iter().copied(), style))
                .map_err(s)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        }
        if !self.curves.is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FONT, 18))
                .draw()
                .map_err(s)?;
        }
        Ok(())
    }
}

/// The turn-angle histogram (density over (-pi, pi] rad; positive = left).
pub fn turn_histogram(stem: &Path, hist: &Histogram) -> Result<Vec<PathBuf>, AnalysisError> {
    turn_histogram_with_models(stem, hist, None)
}

/// The turn-angle histogram with the fitted von Mises and wrapped normal
/// densities over it (the paper's Fig. 4A), their parameters in the legend.
pub fn turn_histogram_with_models(
    stem: &Path,
    hist: &Histogram,
    models: Option<&TurnModels>,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let (x0, x1) = (hist.bin_edges[0], hist.bin_edges[hist.bin_edges.len() - 1]);
    let grid = |f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
        (0..=400)
            .map(|i| {
                let x = x0 + (x1 - x0) * i as f64 / 400.0;
                (x, f(x))
            })
            .collect()
    };
    let curves = match models {
        Some(m) => {
            let (vm, wn) = (&m.von_mises, &m.wrapped_normal);
            vec![
                (
                    format!("von Mises: mu {:.3}, kappa {:.2}", vm.mu_rad, vm.kappa),
                    grid(&|x| von_mises_density(x, vm.mu_rad, vm.kappa)),
                ),
                (
                    format!(
                        "wrapped normal: mu {:.3}, sigma {:.3} rad",
                        wn.mu_rad, wn.sigma_rad
                    ),
                    grid(&|x| wrapped_normal_density(x, wn.mu_rad, wn.sigma_rad)),
                ),
            ]
        }
        None => vec![],
    };
    render(
        stem,
        &Bars {
            title: "Turning angles",
            x_desc: "turning angle (rad), positive = left",
            hist,
            radians: true,
            curves,
        },
    )
}

/// Turn-angle histograms of several groups overlaid: the first as bars, the
/// others as step outlines (the same bins), each in the legend.
pub fn turn_histograms_overlaid(
    stem: &Path,
    groups: &[(&str, &Histogram)],
) -> Result<Vec<PathBuf>, AnalysisError> {
    let Some(&(_, first)) = groups.first() else {
        return Err(AnalysisError::param("groups", 0, "an overlay needs a histogram"));
    };
    let steps = |h: &Histogram| -> Vec<(f64, f64)> {
        let mut pts = vec![(h.bin_edges[0], 0.0)];
        for (e, &d) in h.bin_edges.windows(2).zip(&h.density) {
            pts.push((e[0], d));
            pts.push((e[1], d));
        }
        pts.push((h.bin_edges[h.bin_edges.len() - 1], 0.0));
        pts
    };
    let mut curves = vec![(format!("{} (bars)", groups[0].0), steps(first))];
    curves.extend(groups[1..].iter().map(|(label, h)| (label.to_string(), steps(h))));
    render(
        stem,
        &Bars {
            title: "Turning angles",
            x_desc: "turning angle (rad), positive = left",
            hist: first,
            radians: true,
            curves,
        },
    )
}

/// A distribution's histogram, e.g. speeds (`x_desc` "speed (m/s)").
pub fn distribution(
    stem: &Path,
    title: &str,
    x_desc: &str,
    dist: &Distribution,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let hist = Histogram {
        bin_edges: dist.bin_edges.clone(),
        density: dist.density.clone(),
        count: vec![],
    };
    render(
        stem,
        &Bars {
            title,
            x_desc,
            hist: &hist,
            radians: false,
            curves: vec![],
        },
    )
}

struct Polar<'a>(&'a Histogram);

impl Figure for Polar<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(s)?;
        let h = self.0;
        let rmax = h.density.iter().cloned().fold(0.0, f64::max).max(1e-12);
        let r = rmax * 1.4;
        let mut chart = ChartBuilder::on(root)
            .caption("Turning angles (polar density)", caption_style())
            .margin(30)
            .build_cartesian_2d(-r..r, -r..r)
            .map_err(s)?;
        // Straight ahead is up, left turns to the left (yupi's polar plot).
        let at = |theta: f64, rad: f64| (-rad * theta.sin(), rad * theta.cos());
        let grey = RGBColor(170, 170, 170);
        for k in 1..=4 {
            let rad = rmax * k as f64 / 4.0;
            let circle: Vec<(f64, f64)> = (0..=180).map(|i| at(2.0 * PI * i as f64 / 180.0, rad)).collect();
            chart
                .draw_series(LineSeries::new(circle, grey.stroke_width(1)))
                .map_err(s)?;
            chart
                .draw_series([Text::new(
                    format!("{rad:.2}"),
                    at(PI * 0.75, rad),
                    (FONT, 16).into_font().color(&grey),
                )])
                .map_err(s)?;
        }
        for k in 0..8 {
            let theta = k as f64 * PI / 4.0;
            chart
                .draw_series(LineSeries::new(
                    [at(theta, 0.0), at(theta, rmax)],
                    grey.stroke_width(1),
                ))
                .map_err(s)?;
        }
        for (e, &d) in h.bin_edges.windows(2).zip(&h.density) {
            let mut wedge = vec![(0.0, 0.0)];
            wedge.extend((0..=8).map(|i| at(e[0] + (e[1] - e[0]) * i as f64 / 8.0, d)));
            chart
                .draw_series([Polygon::new(wedge.clone(), color(0).mix(0.75).filled())])
                .map_err(s)?;
            wedge.push((0.0, 0.0));
            chart
                .draw_series(LineSeries::new(wedge, BLACK.mix(0.6).stroke_width(1)))
                .map_err(s)?;
        }
        let label = |t: &str, p: (f64, f64)| Text::new(t.to_string(), p, (FONT, 22).into_font());
        chart
            .draw_series([
                label("0 (ahead)", (-0.09 * r, 1.06 * rmax)),
                label("+π/2 (left)", (-0.99 * r, 0.06 * r)),
                label("−π/2 (right)", (0.73 * r, 0.06 * r)),
                label("π", (-0.02 * r, -1.1 * rmax)),
            ])
            .map_err(s)?;
        Ok(())
    }
}

/// The turn-angle density as a rose: angle 0 (straight on) up, left turns
/// counter-clockwise, radius = density (1/rad).
pub fn turn_polar(stem: &Path, hist: &Histogram) -> Result<Vec<PathBuf>, AnalysisError> {
    render(stem, &Polar(hist))
}

/// Writes the standard set of plots for a report into `dir`: trajectories,
/// msd, local_slope, turn_angles, turn_angles_polar, speed, step_length,
/// and pause_durations and bout_durations when the walker pauses.
pub fn report_plots(
    dir: &Path,
    report: &Report,
    trajs: &[Trajectory],
) -> Result<Vec<PathBuf>, AnalysisError> {
    let tracks: Vec<(&str, &[[f64; 2]])> = trajs
        .iter()
        .map(|t| (t.name.as_str(), t.xy_m.as_slice()))
        .collect();
    let mut files = trajectories(&dir.join("trajectories"), "Trajectories", &tracks)?;
    let label = if trajs.len() == 1 {
        "time-averaged MSD".to_string()
    } else {
        format!("time-averaged MSD, mean of {}", trajs.len())
    };
    files.extend(msd(
        &dir.join("msd"),
        &[(&label, &report.msd)],
        Some(&report.gamma_fit),
    )?);
    files.extend(local_slope(
        &dir.join("local_slope"),
        &report.local_slope,
        Some(report.gamma_fit.lag_range_s),
    )?);
    let hist = report.turn_angles.histogram();
    files.extend(turn_histogram_with_models(
        &dir.join("turn_angles"),
        &hist,
        report.turn_models.as_ref(),
    )?);
    files.extend(turn_polar(&dir.join("turn_angles_polar"), &hist)?);
    files.extend(distribution(
        &dir.join("speed"),
        "Speed distribution",
        "speed (m/s)",
        &report.speed,
    )?);
    files.extend(distribution(
        &dir.join("step_length"),
        "Step lengths",
        "step length (m)",
        &report.step_length,
    )?);
    // Durations of pauses and bouts (log-spaced bins), when there are any.
    for (name, title, d) in [
        ("pause_durations", "Pause durations", &report.pauses.pause),
        ("bout_durations", "Bout (moving) durations", &report.pauses.bout),
    ] {
        if d.n > 0 {
            let dist = Distribution {
                bin_edges: d.bin_edges_s.clone(),
                density: d.density.clone(),
                mean: d.mean_s,
                sd: f64::NAN,
            };
            files.extend(distribution(&dir.join(name), title, "duration (s)", &dist)?);
        }
    }
    Ok(files)
}
