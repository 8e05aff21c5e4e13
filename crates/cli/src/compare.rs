//! `walkertrack compare A... --vs B... --out DIR`, or `compare --runs
//! runs.csv --by COLUMN --out DIR`: groups of trajectories compared
//! (`analysis::groups`): every scalar statistic per group with its interval,
//! permutation tests over the runs, Kolmogorov-Smirnov and Watson's U^2 on
//! the pooled speeds and turns, gamma's z-test; `comparison.json`, the
//! overlaid MSD curves and turn histograms, the runs on the ground.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use analysis::groups::compare_groups;
use analysis::{plot, AnalysisParams, Trajectory};
use anyhow::{bail, Context};

use crate::analyze::GammaMethodArg;
use crate::limits;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The first group's trajectory files (each file's trajectories are runs
    /// of the group).
    #[arg(required_unless_present = "runs")]
    pub files: Vec<PathBuf>,
    /// The second group's trajectory files.
    #[arg(long, num_args = 1.., value_name = "FILE", required_unless_present = "runs", conflicts_with = "runs")]
    pub vs: Vec<PathBuf>,
    /// A CSV with one row per run (a header; a column naming the trajectory
    /// file, relative to the CSV's folder; and the --by column): the groups
    /// are the --by column's values.
    #[arg(long, value_name = "CSV", requires = "by", conflicts_with = "files")]
    pub runs: Option<PathBuf>,
    /// The column of --runs that names each run's group.
    #[arg(long, value_name = "COLUMN")]
    pub by: Option<String>,
    /// The column of --runs that names each run's trajectory file.
    #[arg(long, value_name = "COLUMN", default_value = "trajectory")]
    pub file_column: String,
    /// Labels of the two groups of FILES and --vs.
    #[arg(long, value_name = "A,B", value_delimiter = ',')]
    pub names: Vec<String>,
    /// Output folder for comparison.json and the plots.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// How gamma is fitted (see `analyze`).
    #[arg(long, value_enum, default_value_t = GammaMethodArg::Gls)]
    pub gamma_method: GammaMethodArg,
    /// Bins of the turn-angle histograms over (-pi, pi].
    #[arg(long, default_value_t = 36)]
    pub bins: usize,
    /// The walker's body length (mm), for the pause threshold.
    #[arg(long, value_name = "MM", default_value_t = 10.0)]
    pub body_length_mm: f64,
    /// Random relabellings per permutation test.
    #[arg(long, default_value_t = 9999)]
    pub permutations: usize,
    /// Seed of the permutations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The image scale of yupi tracking data, pixels per metre (see `analyze`).
    #[arg(long, value_name = "PX", default_value_t = sim::walker::ReplayParams::default().pixels_per_m)]
    pub pixels_per_m: f64,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Replace the files of an output folder that is not empty.
    #[arg(long)]
    pub overwrite: bool,
    /// --json (comparison.json), --quiet.
    #[command(flatten)]
    pub summary: crate::output::Summary,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let bins = limits::flag(
        "bins",
        config::limits::count_within(args.bins as u64, 1, analysis::MAX_BINS as u64, "bins over 2 pi"),
    )?;
    limits::flag(
        "body-length-mm",
        config::limits::within(
            args.body_length_mm,
            1e-3,
            1e4,
            "the walker's length in millimetres",
        ),
    )?;
    limits::flag(
        "permutations",
        config::limits::count_within(args.permutations as u64, 0, 1_000_000, "relabellings per test"),
    )?;
    let groups: Vec<(String, Vec<PathBuf>)> = match (&args.runs, &args.by) {
        (Some(csv), Some(column)) => groups_from_runs(csv, column, &args.file_column)?,
        _ => {
            let names = match args.names.as_slice() {
                [a, b] => [a.clone(), b.clone()],
                [] => ["A".to_string(), "B".to_string()],
                other => bail!("--names: {} labels given, two are needed (A,B)", other.len()),
            };
            vec![
                (names[0].clone(), args.files.clone()),
                (names[1].clone(), args.vs.clone()),
            ]
        }
    };
    let mut params = AnalysisParams {
        turn_bins: bins as usize,
        ..Default::default()
    };
    params.gamma.method = args.gamma_method.into();
    params.pauses.body_length_m = args.body_length_mm * 1e-3;
    let mut loaded: Vec<(String, Vec<Trajectory>)> = vec![];
    for (label, files) in &groups {
        let mut trajs = vec![];
        for f in files {
            trajs.extend(
                crate::analyze::read(f, args.pixels_per_m).with_context(|| format!("group {label}"))?,
            );
        }
        loaded.push((label.clone(), trajs));
    }
    let _new_folders = crate::output::NewFolders::note(&args.out);
    crate::output::prepare_dir(&args.out, args.overwrite)?;
    let (comparison, ensembles) = compare_groups(&loaded, &params, args.permutations, args.seed)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let json = serde_json::to_string_pretty(&comparison).context("cannot serialise the comparison")?;
    let json_path = args.out.join("comparison.json");
    experiment::output::write_file(&json_path, json.as_bytes(), args.overwrite)?;
    if !args.no_plots {
        let labels: Vec<&str> = loaded.iter().map(|(l, _)| l.as_str()).collect();
        let curves: Vec<(&str, &analysis::msd::MsdCurve)> =
            labels.iter().zip(&ensembles).map(|(l, r)| (*l, &r.msd)).collect();
        plot::msd(&args.out.join("msd"), &curves, None)?;
        let hists: Vec<analysis::turns::Histogram> =
            ensembles.iter().map(|r| r.turn_angles.histogram()).collect();
        let overlay: Vec<(&str, &analysis::turns::Histogram)> = labels.iter().copied().zip(&hists).collect();
        plot::turn_histograms_overlaid(&args.out.join("turn_angles"), &overlay)?;
        // The runs on the ground, each labelled by its group: RO against
        // MVO of one run is the paper's figure of the ant's two tracks.
        let names: Vec<String> = loaded
            .iter()
            .flat_map(|(label, trajs)| trajs.iter().map(move |t| format!("{label}: {}", t.name)))
            .collect();
        let tracks: Vec<(&str, &[[f64; 2]])> = names
            .iter()
            .zip(loaded.iter().flat_map(|(_, trajs)| trajs))
            .map(|(n, t)| (n.as_str(), t.xy_m.as_slice()))
            .collect();
        plot::trajectories(&args.out.join("trajectories"), "the runs on the ground", &tracks)?;
    }
    for g in &comparison.groups {
        args.summary.say(&format!(
            "{}: {} runs, gamma {:.3} (95 % CI {:.3} to {:.3})",
            g.label,
            g.runs.len(),
            g.ensemble_gamma,
            g.ensemble_gamma_ci95[0],
            g.ensemble_gamma_ci95[1]
        ));
    }
    for p in &comparison.pairs {
        args.summary.say(&format!(
            "{} vs {}: gamma z p = {:.3}, turns Watson U2 p = {:.3}, speeds KS p = {:.3}",
            p.a, p.b, p.gamma_z.p_value, p.turn_watson_u2.p_value, p.speed_ks.p_value
        ));
    }
    args.summary.say(&format!("wrote {}", json_path.display()));
    args.summary.json(&comparison)
}

/// The groups of a runs table: each row's trajectory file (relative to the
/// table's folder) under its `by` value, groups in order of appearance.
fn groups_from_runs(csv: &Path, by: &str, file_column: &str) -> anyhow::Result<Vec<(String, Vec<PathBuf>)>> {
    let text = std::fs::read_to_string(csv).with_context(|| format!("cannot read {}", csv.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        bail!("{}: empty, no header", csv.display());
    };
    let header = split_csv(header).with_context(|| format!("{}:{}", csv.display(), header_line + 1))?;
    let col = |name: &str| {
        header.iter().position(|h| h.trim() == name).with_context(|| {
            format!(
                "{}:{}: no column `{name}` (columns: {})",
                csv.display(),
                header_line + 1,
                header.join(", ")
            )
        })
    };
    let (by_col, file_col) = (col(by)?, col(file_column)?);
    let base = csv.parent().unwrap_or(Path::new("."));
    let mut order: Vec<String> = vec![];
    let mut groups: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for (k, line) in lines {
        let fields = split_csv(line).with_context(|| format!("{}:{}", csv.display(), k + 1))?;
        if fields.len() != header.len() {
            bail!(
                "{}:{}: {} fields, the header has {}",
                csv.display(),
                k + 1,
                fields.len(),
                header.len()
            );
        }
        let group = fields[by_col].trim().to_string();
        let file = fields[file_col].trim();
        if file.is_empty() {
            bail!("{}:{}: column `{file_column}` is empty", csv.display(), k + 1);
        }
        if !groups.contains_key(&group) {
            order.push(group.clone());
        }
        groups.entry(group).or_default().push(base.join(file));
    }
    if order.len() < 2 {
        bail!(
            "{}: column `{by}` has {} value(s); a comparison needs two groups or more",
            csv.display(),
            order.len()
        );
    }
    Ok(order
        .into_iter()
        .map(|g| {
            let files = groups.remove(&g).unwrap_or_default();
            (g, files)
        })
        .collect())
}

/// One CSV line's fields, RFC 4180 quotes (`"a,b"`, `""` inside); a field
/// may not span lines.
fn split_csv(line: &str) -> anyhow::Result<Vec<String>> {
    let mut fields = vec![];
    let mut field = String::new();
    let mut chars = line.trim_end_matches('\r').chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', true) => quoted = false,
            ('"', false) if field.is_empty() => quoted = true,
            (',', false) => fields.push(std::mem::take(&mut field)),
            (c, _) => field.push(c),
        }
    }
    if quoted {
        bail!("a quoted field is not closed");
    }
    fields.push(field);
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_with_quotes() {
        assert_eq!(
            split_csv(r#"a,"b,c","d""e",f"#).unwrap(),
            vec!["a", "b,c", "d\"e", "f"]
        );
        assert!(split_csv(r#"a,"b"#).is_err());
    }

    #[test]
    fn runs_table_groups_in_order_and_names_missing_columns() {
        let dir = std::env::temp_dir().join(format!("walkertrack-compare-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("runs.csv");
        std::fs::write(
            &csv,
            "run,species,trajectory\n1,atta,a1.csv\n2,messor,m1.csv\n3,atta,a2.csv\n",
        )
        .unwrap();
        let g = groups_from_runs(&csv, "species", "trajectory").unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].0, "atta");
        assert_eq!(g[0].1, vec![dir.join("a1.csv"), dir.join("a2.csv")]);
        let err = groups_from_runs(&csv, "floor", "trajectory").unwrap_err();
        assert!(format!("{err:#}").contains("no column `floor`"), "{err:#}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
