//! Floors and walkers from pictures, and the camera effects, end to end
//! through the simulator: reproducible from the seed, the floor where the
//! picture says.

use geometry::Vec2;
use hal::{Drive, Frame, FrameSource};
use sim::floor::{Floor, PhotoFloor};
use sim::{OpenLoopPath, Scenario, Simulator};

/// A hash of every frame's bytes and truth of `frames` frames of `scenario`
/// at `seed`, the robot driving its open-loop programme (motion blur, new
/// floor, shadows moving through the view).
fn fingerprint(scenario: &Scenario, seed: u64, frames: usize) -> u64 {
    let mut s = scenario.clone();
    s.seed = seed;
    let mut sim = Simulator::new(&s).unwrap();
    let mut frame = Frame::new(512, 512);
    let path = OpenLoopPath::default();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for _ in 0..frames {
        sim.command(path.command_at(hal::Clock::now_s(&sim))).unwrap();
        sim.next_frame(&mut frame).unwrap();
        eat(&frame.pixels);
        let t = sim.last_truth().unwrap();
        eat(&t.walker_px.x.to_le_bytes());
        eat(&t.walker_px.y.to_le_bytes());
    }
    h
}

#[test]
fn the_photograph_presets_give_the_same_bytes_for_the_same_seed() {
    for name in ["atta-photo", "atta-ir"] {
        let scenario = Scenario::preset(name).unwrap();
        // 75 frames: the programme drives after 1 s, so the later frames blur.
        let a = fingerprint(&scenario, 3, 75);
        assert_eq!(a, fingerprint(&scenario, 3, 75), "{name}");
        assert_ne!(a, fingerprint(&scenario, 4, 75), "{name}");
    }
}

#[test]
fn the_photograph_presets_draw_what_they_say() {
    for name in ["atta-photo", "atta-ir"] {
        let s = Scenario::preset(name).unwrap();
        let mut sim = Simulator::new(&s).unwrap();
        let mut frame = Frame::new(512, 512);
        sim.next_frame(&mut frame).unwrap();
        let truth = sim.last_truth().unwrap().walker_px;
        // The walker's 9 x 9 pixels against a ring 20 to 30 px away.
        let (u, v) = (truth.x.round() as i64, truth.y.round() as i64);
        let mean = |r0: i64, r1: i64| {
            let (mut sum, mut n) = (0.0, 0.0);
            for dv in -r1..=r1 {
                for du in -r1..=r1 {
                    if du.abs().max(dv.abs()) >= r0 {
                        sum += f64::from(frame.pixels[((v + dv) * 512 + u + du) as usize]);
                        n += 1.0;
                    }
                }
            }
            sum / n
        };
        let (walker, floor) = (mean(0, 4), mean(20, 30));
        if name == "atta-ir" {
            assert!(
                walker > floor + 15.0,
                "{name}: walker {walker:.0}, floor {floor:.0}"
            );
        } else {
            assert!(
                walker < floor - 25.0,
                "{name}: walker {walker:.0}, floor {floor:.0}"
            );
        }
    }
}

#[test]
fn a_tiny_floor_picture_is_tiled_under_the_camera_as_sampled() {
    // A 4 x 4 picture of 1 cm pixels, written to a file and read back
    // through a scenario: frames show its bilinear, mirror-tiled levels.
    let dir = std::env::temp_dir().join(format!("walkertrack-photo-floor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let grey: Vec<u8> = (0..16).map(|k| 40 + 10 * k as u8).collect();
    let png = sim::picture::encode_png(4, 4, &grey, None).unwrap();
    std::fs::write(dir.join("tiny.png"), png).unwrap();
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        "[floor]\nimage = \"tiny.png\"\nimage_m_per_px = 0.01\nmean_level = 115\n\
         [sensor]\nnoise_sigma_level = 0\nvignetting = 0\n",
    )
    .unwrap();
    let s = Scenario::load_overrides(Scenario::atta(), &config, &[]).unwrap();
    assert_eq!(s.floor.image, dir.join("tiny.png"));
    let photo = PhotoFloor::load(&s.floor).unwrap();
    let floor = Floor::new(&s.floor, s.seed).unwrap();
    let mut sim = Simulator::new(&s).unwrap();
    let mut frame = Frame::new(512, 512);
    sim.next_frame(&mut frame).unwrap();
    let truth = *sim.last_truth().unwrap();
    let camera = *sim.camera_model();
    let mut worst = 0.0f64;
    for v in (0..512).step_by(9) {
        for u in (0..512).step_by(11) {
            let p = camera.pixel_to_ground(&truth.camera, Vec2::new(u as f64, v as f64));
            if p.distance(truth.walker.position) < 0.02 {
                continue;
            }
            let want = photo.radiance(p.x, p.y);
            assert_eq!(want, floor.radiance(p.x, p.y));
            worst = worst.max((f64::from(frame.pixels[v * 512 + u]) - want).abs());
        }
    }
    // The texture cache's texels round to whole levels, and are sampled
    // bilinearly again: within a level and a half.
    assert!(worst <= 1.5, "worst {worst} levels off the picture");
    // Mirrored: column 6 reads column 1 and column 17 (two periods on) too; column 3 differs.
    let at = |x: f64, y: f64| photo.radiance(x, y);
    assert!((at(0.015, -0.025) - at(0.065, -0.025)).abs() < 1e-9);
    assert!((at(0.015, -0.025) - at(0.035, -0.025)).abs() > 1.0);
    assert!((at(0.015, -0.025) - at(0.175, -0.025)).abs() < 1e-9);
}
