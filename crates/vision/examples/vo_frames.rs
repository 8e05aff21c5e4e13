//! Writes a simulated visual-odometry sequence (the figure-of-eight drive
//! of `tests/vo_support`) as PGM frames with `truth.csv`, and measures this
//! crate's registration of every consecutive pair on the same frames, for
//! `tools/opencv_vo_compare.py` to compare with OpenCV's pipeline.
//!
//! `cargo run --release -p walkertrack-vision --example vo_frames -- DIR [FRAMES] [PRESET] [SEED]`
//!
//! Printed: per pair (a new reference every pair, as OpenCV's
//! goodFeaturesToTrack + LK + estimateAffinePartial2D does) the median time
//! and the error of the step against the truth; and the drift of the whole
//! sequence by [`VisualOdometry`] (keyframes) and by chaining the pairs.

use std::io::Write;
use std::time::Instant;

use geometry::{CameraModel, Pose2};
use vision::{
    pixel_motion_to_pose, pose_to_pixel_motion, GrayView, MotionEstimator, VisualOdometry,
    VisualOdometryParams,
};

#[path = "../tests/vo_support/mod.rs"]
mod vo_support;

fn view(pixels: &[u8]) -> GrayView<'_> {
    GrayView::new(512, 512, pixels).expect("512 x 512")
}

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let Some(dir) = args.get(1) else {
        eprintln!("usage: vo_frames DIR [FRAMES] [PRESET] [SEED]");
        std::process::exit(2);
    };
    let count: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(600);
    let preset = args.get(3).map_or("atta", String::as_str);
    let seed: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
    std::fs::create_dir_all(dir)?;
    let mut truth_csv = std::fs::File::create(format!("{dir}/truth.csv"))?;
    writeln!(truth_csv, "frame,camera_x,camera_y,camera_theta")?;
    let mut frames = Vec::with_capacity(count);
    let mut poses = Vec::with_capacity(count);
    let mut k = 0;
    vo_support::for_each_frame(preset, seed, count, |pixels, truth| {
        frames.push(pixels.to_vec());
        poses.push(truth.camera);
        let c = truth.camera;
        writeln!(truth_csv, "{k},{},{},{}", c.x, c.y, c.theta).expect("truth.csv");
        let mut pgm = b"P5\n512 512\n255\n".to_vec();
        pgm.extend_from_slice(pixels);
        std::fs::write(format!("{dir}/frame_{k:06}.pgm"), pgm).expect("frame");
        k += 1;
    });

    let camera = CameraModel::default();
    let params = VisualOdometryParams::default();
    let path_m: f64 = poses
        .windows(2)
        .map(|w| w[0].translation().distance(w[1].translation()))
        .sum();
    let drift = |pose: &Pose2| {
        let truth = poses[0].between(&poses[count - 1]);
        100.0 * pose.translation().distance(truth.translation()) / path_m
    };

    // Pairs, a new reference each time; predicted by the previous pair's motion.
    let mut estimator = MotionEstimator::new(params.clone(), 512, 512).expect("params");
    let (mut times_us, mut errors_px) = (Vec::new(), Vec::new());
    let mut chained = geometry::Similarity2::IDENTITY;
    let mut previous = None;
    let mut failed = 0;
    for i in 0..count - 1 {
        let start = Instant::now();
        estimator.set_reference(&view(&frames[i]), None).expect("frame");
        let e = estimator
            .estimate(&view(&frames[i + 1]), None, previous.as_ref())
            .expect("frame");
        times_us.push(start.elapsed().as_secs_f64() * 1e6);
        let truth = pose_to_pixel_motion(&camera, &poses[i].between(&poses[i + 1]));
        let centre = geometry::Vec2::new(255.5, 255.5);
        errors_px.push(e.motion.apply(centre).distance(truth.apply(centre)));
        failed += usize::from(!e.is_ok());
        chained = chained.compose(&e.motion);
        previous = Some(e.motion);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let chained_pose = pixel_motion_to_pose(&camera, &chained);
    println!(
        "walkertrack pairs: median {:.0} us/pair, median step error {:.4} px, {failed} failed; \
         chained drift {:.3} % of {path_m:.2} m",
        median(&mut times_us),
        median(&mut errors_px),
        drift(&chained_pose)
    );

    let mut vo = VisualOdometry::new(params, 512, 512).expect("params");
    let mut times_us = Vec::new();
    let mut last = None;
    for f in &frames {
        let start = Instant::now();
        last = Some(vo.process(&view(f), None, None).expect("frame"));
        times_us.push(start.elapsed().as_secs_f64() * 1e6);
    }
    let pose = pixel_motion_to_pose(&camera, &last.expect("frames").pose_px);
    println!(
        "walkertrack VisualOdometry (keyframes): median {:.0} us/frame, drift {:.3} % of {path_m:.2} m",
        median(&mut times_us),
        drift(&pose)
    );
    Ok(())
}
