//! Reading footage from a folder of 512 x 512 PNG frames: simulated frames
//! of the `atta` floor (the camera driving at 5 cm/s, so every frame
//! differs), saved with the `png` crate's default compression as a user's
//! extraction tool would. `cargo bench -p walkertrack-footage`.
//!
//! - `read_png_grey`: 8-bit grey PNGs, decoded straight into the frame.
//! - `read_png_rgb`: the same frames saved as RGB (what most tools write
//!   from colour cameras), decoded and converted to grey.
//!
//! Both count frames, so divan reports frames per second; a 30 fps footage
//! imports in real time while one frame takes under 33 ms.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use footage::{FootageSource, SourceOptions};
use hal::{Drive, Frame, FrameSource};
use robot::WheelSpeeds;

fn main() {
    divan::main();
}

const FRAMES: usize = 30;
const SIZE_PX: u32 = 512;

fn simulated_frames(count: usize) -> Vec<Frame> {
    let scenario = sim::Scenario::preset("atta").expect("preset");
    let mut world = sim::Simulator::new(&scenario).expect("simulator");
    world
        .command(WheelSpeeds {
            right_m_s: 0.055,
            left_m_s: 0.045,
        })
        .expect("command");
    let mut frame = Frame::new(SIZE_PX, SIZE_PX);
    (0..count)
        .map(|_| {
            world.next_frame(&mut frame).expect("frame");
            frame.clone()
        })
        .collect()
}

fn write_png(path: &Path, colour: png::ColorType, data: &[u8]) {
    let file = BufWriter::new(File::create(path).expect("create png"));
    let mut encoder = png::Encoder::new(file, SIZE_PX, SIZE_PX);
    encoder.set_color(colour);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("png header");
    writer.write_image_data(data).expect("png data");
}

/// A folder of the simulated frames as PNGs of `colour`, made once per run.
fn folder(name: &str, colour: png::ColorType) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("footage-bench")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("bench folder");
    for (k, frame) in simulated_frames(FRAMES).iter().enumerate() {
        let data: Vec<u8> = match colour {
            png::ColorType::Rgb => frame.pixels.iter().flat_map(|&v| [v, v, v]).collect(),
            _ => frame.pixels.clone(),
        };
        write_png(&dir.join(format!("frame_{k}.png")), colour, &data);
    }
    dir
}

fn read_all(bencher: Bencher, dir: &Path) {
    let options = SourceOptions {
        fps: Some(30.0),
        ..SourceOptions::default()
    };
    let mut frame = Frame::new(SIZE_PX, SIZE_PX);
    bencher.counter(ItemsCount::new(FRAMES)).bench_local(|| {
        let mut source = FootageSource::open(dir, &options).expect("open");
        while source.read_frame(&mut frame).expect("frame") {
            black_box(&frame.pixels);
        }
    });
}

#[divan::bench(sample_count = 20)]
fn read_png_grey(bencher: Bencher) {
    read_all(bencher, &folder("grey", png::ColorType::Grayscale));
}

#[divan::bench(sample_count = 20)]
fn read_png_rgb(bencher: Bencher) {
    read_all(bencher, &folder("rgb", png::ColorType::Rgb));
}
