//! `walkertrack reconstruct INPUT --out DIR`: the walker's trajectory on the
//! ground from a recording, or from footage with `--m-per-px` and `--fps`:
//! a folder of images, read where it is, or a video file, first imported
//! into `DIR/footage.mcap` (ffmpeg reads a video only in order). Footage has
//! no encoder ticks: MVO alone places the camera. Several inputs (or a
//! folder or pattern of them) are a batch (`crate::batch`, the `batch`
//! library): each into `DIR/NAME/`, `DIR/runs.csv`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use experiment::progress::reconstruction_units;
use experiment::{Progress, Stage};
use reconstruct::{output, CameraSource, Corrections, PolarityChoice, ReconstructParams};

use crate::output::prepare_dir;
use crate::progress::Bars;

#[derive(clap::Args)]
pub struct Args {
    /// Recordings (`recording.mcap`), folders of images, video files, or
    /// folders and glob patterns (quoted: `'runs/*/recording.mcap'`) of
    /// them: more than one is a batch, each run into DIR/NAME/ and a row of
    /// DIR/runs.csv.
    #[arg(value_name = "INPUT", required = true)]
    inputs: Vec<PathBuf>,
    /// Output folder: the run's files, or for a batch one folder per input
    /// (named after it) and runs.csv.
    #[arg(long, short = 'o', value_name = "DIR")]
    out: PathBuf,
    /// Camera trajectory that places the walker: wheel odometry, visual odometry, or both fused.
    /// (Default: fused, or the --config file's `camera`.) `all`: the default's files, and the
    /// walker under each of the three in trajectory_ro.csv, trajectory_mvo.csv and
    /// trajectory_fused.csv (for `walkertrack compare`).
    #[arg(long, value_enum)]
    camera: Option<Camera>,
    /// CSV `frame,u,v` (or `frame,absent`) of hand corrections, applied on top of detection.
    #[arg(long, value_name = "FILE")]
    corrections: Option<PathBuf>,
    /// CSV `frame,x,y[,of][,name]` of surveyed reference points (ground metres, the frame
    /// the walker, or with `of` = camera the camera's centre, passed each): the error at
    /// each, per camera source, goes into reconstruction.json (`reference`).
    #[arg(long, value_name = "FILE")]
    reference: Option<PathBuf>,
    /// Footage only: ground distance of one pixel, metres.
    #[arg(long, value_name = "M")]
    m_per_px: Option<f64>,
    /// Footage only: frames per second.
    #[arg(long, value_name = "F")]
    fps: Option<f64>,
    /// Settings in TOML: `[detection]` (walker_length_mm, polarity,
    /// view_offsets_s, ...), `[vo]`, `[fusion]`, `[refine]`; see
    /// docs/reconstruction.md. Flags given here override the file.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// The walker's body length, mm (default 12, an Atta worker); every
    /// pixel size of the detection follows from it and the scale.
    #[arg(long, value_name = "MM")]
    walker_length_mm: Option<f64>,
    /// Whether the walker is darker or brighter than the floor (default: found).
    #[arg(long, value_enum)]
    polarity: Option<PolarityArg>,
    /// Where the walker is in the start frame, pixels (column, row); without
    /// it the walker is the thing that moves against the floor.
    #[arg(long, value_name = "U,V", value_parser = parse_pixel)]
    start_pixel: Option<[f64; 2]>,
    /// The frame index --start-pixel refers to (default 0).
    #[arg(long, value_name = "N", requires = "start_pixel")]
    start_frame: Option<u64>,
    /// Skip the second pass that measures the walker against a background
    /// from neighbouring frames aligned by the camera's motion.
    #[arg(long)]
    no_refine: bool,
    /// Also write the walker's trajectory as yupi's CSV (`trajectory_yupi.csv`,
    /// what `yupi.core.CSVSerializer.load` reads), beside trajectory.csv,
    /// trajectory.json (yupi's JSON) and trajectory.npz (numpy's).
    #[arg(long)]
    yupi_csv: bool,
    /// Also write the walker's poses as MCAP for Foxglove (`walker.mcap`,
    /// topic /walker/ground, at the recording's times: open it beside the
    /// recording).
    #[arg(long)]
    mcap: bool,
    /// Also write the walker's poses as ROS 2 MCAP (`walker_ros2.mcap`,
    /// geometry_msgs/msg/PoseStamped in CDR on /walker/ground).
    #[arg(long)]
    ros2: bool,
    /// Worker threads (default: every core); a batch shares them out
    /// between the runs it does at once.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// A batch's runs at once (default: as many as threads, each on one).
    #[arg(long, value_name = "N", default_value_t = 0)]
    jobs: usize,
    /// Replace the files of an existing, non-empty --out folder.
    #[arg(long)]
    overwrite: bool,
    /// --json (reconstruction.json; for a batch one object per run,
    /// runs.csv's columns), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum PolarityArg {
    Auto,
    Dark,
    Bright,
}

fn parse_pixel(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [u, v] = parts[..] else {
        return Err(format!(
            "`{text}`: give the pixel as U,V (column,row), e.g. 256,240"
        ));
    };
    let number = |s: &str| {
        s.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{s}` is not a number"))
    };
    Ok([number(u)?, number(v)?])
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Camera {
    Ro,
    Mvo,
    Fused,
    All,
}

/// What every run of a command shares: read and checked once.
struct Settings {
    corrections: Corrections,
    reference: Option<Vec<reconstruct::reference::ReferencePoint>>,
    params: ReconstructParams,
}

/// One run: its input, its folder, whether it draws bars, and where its
/// words go (stderr, or a batch's lines for the run).
struct One<'a> {
    input: &'a Path,
    out: &'a Path,
    quiet: bool,
    voice: &'a crate::batch::Voice<'a>,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let expanded = batch::expand(&args.inputs, batch::InputKind::Reconstruct)?;
    let settings = settings(args)?;
    if !expanded.batch {
        let voice = crate::batch::Voice {
            say: &|text| args.summary.say(text),
            note: &|text| eprintln!("walkertrack: {text}"),
        };
        let one = One {
            input: &expanded.inputs[0],
            out: &args.out,
            quiet: args.summary.quiet,
            voice: &voice,
        };
        reconstruct_one(args, &settings, &one)?;
        return args.summary.json_file(&args.out.join(output::SUMMARY_JSON));
    }
    if let Some(flag) = args.one_input_flag() {
        anyhow::bail!(
            "{flag} belongs to one input, and {} inputs were given: reconstruct that one on its own",
            expanded.inputs.len()
        );
    }
    let names = batch::run_names(&expanded.inputs)?;
    let runs = batch::plan(&expanded.inputs, &names, &args.out);
    let (jobs, threads) = batch::share(runs.len(), args.threads, args.jobs);
    let mut settings = settings;
    settings.params.threads = threads;
    let batch_args = crate::batch::BatchArgs {
        out: &args.out,
        jobs,
        quiet: args.summary.quiet,
        overwrite: args.overwrite,
        json: args.summary.json,
        what: "reconstructing",
    };
    crate::batch::run(&batch_args, &runs, &|run, voice| {
        let one = One {
            input: &run.input,
            out: &run.out,
            quiet: true,
            voice,
        };
        reconstruct_one(args, &settings, &one)
    })
}

impl Args {
    /// The first flag given that belongs to one input only (frames and
    /// pixels of that input), which a batch refuses.
    pub fn one_input_flag(&self) -> Option<&'static str> {
        [
            (self.corrections.is_some(), "--corrections"),
            (self.reference.is_some(), "--reference"),
            (self.start_pixel.is_some(), "--start-pixel"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag))
    }

    /// `--m-per-px`, footage's scale, where given.
    pub fn footage_m_per_px(&self) -> Option<f64> {
        self.m_per_px
    }
}

fn settings(args: &Args) -> anyhow::Result<Settings> {
    let corrections = match &args.corrections {
        Some(path) => Corrections::load(path)?,
        None => Corrections::default(),
    };
    // Read before the work, so a bad file costs nothing.
    let reference = args
        .reference
        .as_deref()
        .map(reconstruct::reference::load)
        .transpose()?;
    let camera = args.camera.and_then(|camera| match camera {
        Camera::Ro => Some(CameraSource::Ro),
        Camera::Mvo => Some(CameraSource::Mvo),
        Camera::Fused => Some(CameraSource::Fused),
        Camera::All => None,
    });
    let mut params = match &args.config {
        Some(path) => ReconstructParams::load(path)?,
        None => ReconstructParams::default(),
    };
    if let Some(camera) = camera {
        params.camera = camera;
    }
    params.threads = crate::limits::threads(args.threads)?;
    if args.no_refine {
        params.refine.enabled = false;
    }
    if let Some(mm) = args.walker_length_mm {
        params.detection.walker_length_mm = mm;
    }
    if let Some(polarity) = args.polarity {
        params.detection.polarity = match polarity {
            PolarityArg::Auto => PolarityChoice::Auto,
            PolarityArg::Dark => PolarityChoice::Dark,
            PolarityArg::Bright => PolarityChoice::Bright,
        };
    }
    if let Some(pixel) = args.start_pixel {
        params.detection.start_pixel = Some(pixel);
        params.detection.start_frame = args.start_frame.unwrap_or(0);
    }
    params
        .detection
        .validate()
        .context("check --walker-length-mm and --start-pixel")?;
    if args.jobs > 1024 {
        anyhow::bail!("--jobs: {}: at most 1024 runs at once", args.jobs);
    }
    if let Some(fps) = args.fps {
        crate::limits::fps(fps)?;
    }
    if let Some(m_per_px) = args.m_per_px {
        crate::limits::m_per_px(m_per_px)?;
    }
    Ok(Settings {
        corrections,
        reference,
        params,
    })
}

/// Reconstructs `one.input` into `one.out`.
fn reconstruct_one(args: &Args, settings: &Settings, one: &One) -> anyhow::Result<()> {
    let Settings {
        corrections,
        reference,
        params,
    } = settings;
    let (say, note) = (one.voice.say, one.voice.note);
    let is_recording = one.input.is_file()
        && std::fs::File::open(one.input)
            .and_then(|mut f| {
                let mut magic = [0u8; 8];
                std::io::Read::read_exact(&mut f, &mut magic).map(|()| magic == *b"\x89MCAP0\r\n")
            })
            .unwrap_or(false);
    if !is_recording && !one.input.exists() {
        anyhow::bail!("{}: no such file or folder", one.input.display());
    }
    let named_mcap = one
        .input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    if !is_recording && named_mcap && one.input.is_file() {
        // Named as a recording: not footage to ask a scale for.
        let size = std::fs::metadata(one.input).map_or(0, |m| m.len());
        anyhow::bail!(
            "{}: not a recording: {}; walkertrack's recordings are what `simulate` and `robot` write \
             (`walkertrack inspect FILE` describes one)",
            one.input.display(),
            if size == 0 {
                "the file is empty".to_string()
            } else {
                format!("its {size} bytes do not start with the MCAP magic bytes")
            }
        );
    }
    if one.input.is_file() && crate::analyze::is_tracking_data(one.input) {
        anyhow::bail!(
            "{}: yupi tracking data (the walker's image positions and the camera's motion), not footage \
             or a recording: `walkertrack analyze {}` rebuilds its ground trajectory and analyses it",
            one.input.display(),
            one.input.display()
        );
    }
    if is_recording && (args.m_per_px.is_some() || args.fps.is_some()) {
        anyhow::bail!(
            "{}: --m-per-px and --fps are for footage; a recording holds its own calibration",
            one.input.display()
        );
    }
    let _new_folders = crate::output::NewFolders::note(one.out);
    prepare_dir(one.out, args.overwrite)?;
    // A folder of images is read where it is, each image decoded when a
    // pass needs it; a video (which ffmpeg reads only in order) is
    // imported into a recording first.
    // The wall-clock time of the first frame's image, where the walker's
    // MCAP poses start (footage has no wall clock: the fixed epoch its
    // imported recording has too).
    let mut first_frame_ns = recording::SIMULATION_EPOCH_NS;
    let (store, input_path): (Box<dyn reconstruct::FrameStore>, PathBuf) = if is_recording {
        // Verified: a damaged chunk is skipped (its frames missing, as
        // dropped ones are), not a reason to reconstruct nothing.
        let recording = recording::Recording::open_verified(one.input)?;
        if recording.recovery().truncated {
            note(&format!(
                "note: {} was cut off; using the {} frames recovered",
                one.input.display(),
                recording.frame_count()
            ));
        }
        if recording.recovery().damaged {
            note(&format!(
                "note: {} is damaged; reconstructing the {} frames that are sound",
                one.input.display(),
                recording.frame_count()
            ));
            for line in crate::recover::describe_damaged(&recording.damaged_frames()) {
                note(&format!("note: skipped {line}"));
            }
        }
        first_frame_ns = recording
            .start_time_ns()
            .saturating_add(recording::time_ns(recording.frame_time_s(0).unwrap_or(0.0)));
        (Box::new(recording), one.input.to_path_buf())
    } else if one.input.is_dir() {
        let (m_per_px, fps) = footage_scale(args, one)?;
        let images = reconstruct::ImageFootage::open(one.input, m_per_px, fps)?;
        (Box::new(images), one.input.to_path_buf())
    } else {
        let path = import_footage(args, one)?;
        (Box::new(recording::Recording::open(&path)?), path)
    };
    let bars = Bars::new(!one.quiet);
    bars.start(Stage {
        what: "reconstructing",
        unit: "frames",
        total: Some(reconstruction_units(store.frame_count() as u64, params)),
    });
    let reconstruction = reconstruct::reconstruct(store.as_ref(), params, corrections, &|n| bars.advance(n));
    bars.finish();
    let mut reconstruction =
        reconstruction.with_context(|| format!("cannot reconstruct {}", input_path.display()))?;
    if let Some(points) = &reference {
        let errors = reconstruct::reference::reference_errors(&reconstruction, points)?;
        for p in &errors.points {
            let mm = |e: Option<f64>| e.map_or("-".to_string(), |e| format!("{:.1}", e * 1e3));
            say(&format!(
                "reference {} (frame {}): error RO {} mm, MVO {} mm, fused {} mm",
                p.name,
                p.frame,
                mm(p.ro_m),
                mm(p.mvo_m),
                mm(p.fused_m)
            ));
        }
        reconstruction.summary.reference = Some(errors);
    }
    if matches!(args.camera, Some(Camera::All)) {
        reconstruction.summary.walker_by_camera = output::write_by_source(&reconstruction, one.out)?;
    }
    output::write_all(&reconstruction, one.out, "walker")?;
    if args.yupi_csv {
        output::write_yupi_csv(&reconstruction, one.out, "walker")?;
    }
    for (wanted, flavour) in [
        (args.mcap, recording::export::Flavour::Foxglove),
        (args.ros2, recording::export::Flavour::Ros2),
    ] {
        if wanted {
            output::write_walker_mcap(&reconstruction, one.out, first_frame_ns, flavour)?;
        }
    }
    // So that `review DIR` and `report DIR` find the frames and re-run
    // with the same settings.
    let folder = !is_recording && one.input.is_dir();
    review::Source {
        input: input_path.clone(),
        m_per_px: args.m_per_px.filter(|_| folder),
        fps: args.fps.filter(|_| folder),
        params: params.clone(),
    }
    .save(one.out)?;
    let s = &reconstruction.summary;
    say(&format!(
        "{} frames, {} detected, {} doubtful, {} missing; walker {:.3} m, camera {:.3} m ({})",
        s.frames,
        s.detected_frames,
        s.doubtful_frames,
        s.missing_frames,
        s.walker_path_m,
        s.camera_path_m,
        s.camera.name()
    ));
    if let Some(w) = &s.walker {
        say(&format!(
            "against the truth: walker {:.2} mm RMS (final {:.2} mm); camera drift RO {}, MVO {}, fused {}",
            w.ate_m * 1e3,
            w.final_error_m * 1e3,
            drift(&s.camera_ro),
            drift(&s.camera_mvo),
            drift(&s.camera_fused)
        ));
    }
    if let Some(w) = &s.walker_by_camera {
        say(&format!(
            "walker under each camera (trajectory_ro.csv, _mvo, _fused): RO {:.2} mm, MVO {:.2} mm, fused {:.2} mm RMS",
            w.ro.ate_m * 1e3,
            w.mvo.ate_m * 1e3,
            w.fused.ate_m * 1e3
        ));
    }
    if !s.doubtful.is_empty() {
        let listed: Vec<String> = s.doubtful.iter().take(20).map(u64::to_string).collect();
        say(&format!(
            "look at frames {}{} (doubtful or missing; all in {})",
            listed.join(", "),
            if s.doubtful.len() > 20 { ", ..." } else { "" },
            one.out.join(output::SUMMARY_JSON).display()
        ));
    }
    Ok(())
}

fn drift(errors: &Option<reconstruct::CameraErrors>) -> String {
    errors
        .map(|e| format!("{:.3} %", e.drift_percent))
        .unwrap_or_else(|| "-".to_string())
}

/// Imports footage into `DIR/footage.mcap`.
/// Footage's scale and frame rate, which the user must give.
fn footage_scale(args: &Args, one: &One) -> anyhow::Result<(f64, f64)> {
    let (Some(m_per_px), Some(fps)) = (args.m_per_px, args.fps) else {
        anyhow::bail!(
            "{}: footage needs --m-per-px (metres per pixel) and --fps (frames per second)",
            one.input.display()
        );
    };
    Ok((m_per_px, fps))
}

fn import_footage(args: &Args, one: &One) -> anyhow::Result<PathBuf> {
    let (m_per_px, fps) = footage_scale(args, one)?;
    let options = footage::ImportOptions {
        m_per_px,
        source: footage::SourceOptions {
            fps: Some(fps),
            ..Default::default()
        },
        sync_to_disk: false,
    };
    let out = one.out.join(FOOTAGE_FILE);
    let bars = Bars::new(!one.quiet);
    // A video's frames are counted as they come: ffmpeg does not say how
    // many there are.
    bars.start(Stage {
        what: "importing",
        unit: "frames",
        total: None,
    });
    let mut imported = 0;
    let mut tick = |frames: u64| {
        bars.advance(frames.saturating_sub(imported));
        imported = frames;
    };
    let summary = footage::import(one.input, &options, &out, args.overwrite, Some(&mut tick));
    bars.finish();
    let summary = summary?;
    (one.voice.say)(&format!(
        "imported {} frames of {}x{} at {} fps into {}",
        summary.frames,
        summary.width_px,
        summary.height_px,
        summary.fps,
        out.display()
    ));
    Ok(out)
}

/// Footage imported as a recording, inside the output folder.
pub const FOOTAGE_FILE: &str = "footage.mcap";
