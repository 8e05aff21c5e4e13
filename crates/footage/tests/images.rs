//! Folders of images as footage: tiny PNGs written here (grey, RGB, RGBA,
//! 16-bit, palette, 1-bit), the natural order of their names, the files
//! ignored, the errors (size mismatch, empty folder, corrupt and cut-off
//! files, bad options), the timing, and JPEGs (`tests/data/`, made with
//! libjpeg's `cjpeg` from the values asserted here).

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use footage::{FootageError, FootageSource, SourceOptions};
use hal::{Clock, Frame, FrameSource, HalError};

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("footage-images")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    colour: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) {
    write_png_with(path, width, height, colour, depth, data, |_| {});
}

fn write_png_with(
    path: &Path,
    width: u32,
    height: u32,
    colour: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
    setup: impl FnOnce(&mut png::Encoder<'_, BufWriter<File>>),
) {
    let file = BufWriter::new(File::create(path).expect("create png"));
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(colour);
    encoder.set_depth(depth);
    setup(&mut encoder);
    let mut writer = encoder.write_header().expect("png header");
    writer.write_image_data(data).expect("png data");
}

/// A grey 4 x 3 frame whose pixels tell frame `k` apart.
fn grey_pixels(k: u8) -> Vec<u8> {
    (0..12).map(|i| k.wrapping_mul(17).wrapping_add(i * 3)).collect()
}

fn write_grey(dir: &Path, name: &str, k: u8) {
    write_png(
        &dir.join(name),
        4,
        3,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &grey_pixels(k),
    );
}

fn options(fps: f64) -> SourceOptions {
    SourceOptions {
        fps: Some(fps),
        ..SourceOptions::default()
    }
}

/// Every frame of `dir`, or the first error.
fn read_all(dir: &Path, options: &SourceOptions) -> Result<Vec<Frame>, FootageError> {
    let mut source = FootageSource::open(dir, options)?;
    let (width, height) = source.frame_size();
    let mut frame = Frame::new(width, height);
    let mut frames = Vec::new();
    while source.read_frame(&mut frame)? {
        frames.push(frame.clone());
    }
    Ok(frames)
}

#[test]
fn grey_frames_come_in_natural_order_with_camera_timing() {
    let dir = scratch("natural");
    // Written out of order; k is the position the frame must come at.
    write_grey(&dir, "frame_10.png", 3);
    write_grey(&dir, "frame_2.png", 1);
    write_grey(&dir, "frame_1.png", 0);
    write_grey(&dir, "frame_9.PNG", 2);
    // Not frames: another file, a hidden macOS resource file that claims to
    // be a PNG, and a folder named like one.
    std::fs::write(dir.join("notes.txt"), "walker 3, 21 degrees").unwrap();
    std::fs::write(dir.join("._frame_0.png"), b"\x00\x05\x16\x07 not a png").unwrap();
    std::fs::create_dir(dir.join("frame_0.png")).unwrap();

    let options = SourceOptions {
        fps: Some(30.0),
        exposure_s: 0.004,
        ..SourceOptions::default()
    };
    let mut source = FootageSource::open(&dir, &options).unwrap();
    assert_eq!(source.frame_size(), (4, 3));
    assert_eq!(source.frame_count(), Some(4));
    assert_eq!(source.fps(), 30.0);
    assert_eq!(source.now_s(), 0.0);
    let mut frame = Frame::new(4, 3);
    for k in 0..4u8 {
        source.next_frame(&mut frame).unwrap();
        assert_eq!(frame.pixels, grey_pixels(k), "frame {k}");
        assert_eq!(frame.index, u64::from(k));
        assert_eq!(frame.capture_time_s, f64::from(k) / 30.0);
        assert_eq!(frame.available_time_s, frame.capture_time_s);
        assert_eq!(frame.exposure_s, 0.004);
        assert_eq!(source.now_s(), frame.available_time_s);
    }
    assert_eq!(source.frames_read(), 4);
    assert!(matches!(
        source.next_frame(&mut frame),
        Err(HalError::EndOfStream { .. })
    ));
    assert!(!source.read_frame(&mut frame).unwrap());
}

#[test]
fn colour_sixteen_bit_and_palette_pngs_become_grey() {
    let dir = scratch("colours");
    let (w, h) = (2, 1);
    // (255, 0, 0) and (0, 0, 255): BT.601 luma 76 and 29.
    write_png(
        &dir.join("f1.png"),
        w,
        h,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &[255, 0, 0, 0, 0, 255],
    );
    // Alpha ignored: (0, 255, 0) at alpha 0 is still 150; grey 200 stays 200.
    write_png(
        &dir.join("f2.png"),
        w,
        h,
        png::ColorType::Rgba,
        png::BitDepth::Eight,
        &[0, 255, 0, 0, 200, 200, 200, 255],
    );
    // 16-bit grey: 0x8000 rounds to 128, 0xffff is white.
    write_png(
        &dir.join("f3.png"),
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &[0x80, 0x00, 0xff, 0xff],
    );
    // 16-bit RGB: grey 0x4040 (= 64 * 257) is exactly 64; pure 16-bit green 150.
    write_png(
        &dir.join("f4.png"),
        w,
        h,
        png::ColorType::Rgb,
        png::BitDepth::Sixteen,
        &[0x40, 0x40, 0x40, 0x40, 0x40, 0x40, 0, 0, 0xff, 0xff, 0, 0],
    );
    // A palette image: entries 1 (grey 90) and 0 (blue).
    write_png_with(
        &dir.join("f5.png"),
        w,
        h,
        png::ColorType::Indexed,
        png::BitDepth::Eight,
        &[1, 0],
        |encoder| encoder.set_palette(vec![0, 0, 255, 90, 90, 90]),
    );
    // 1-bit grey: black and white, packed in one byte.
    write_png(
        &dir.join("f6.png"),
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::One,
        &[0b0100_0000],
    );
    // Grey with alpha.
    write_png(
        &dir.join("f7.png"),
        w,
        h,
        png::ColorType::GrayscaleAlpha,
        png::BitDepth::Eight,
        &[33, 0, 44, 255],
    );

    let frames = read_all(&dir, &options(10.0)).unwrap();
    let pixels: Vec<Vec<u8>> = frames.into_iter().map(|f| f.pixels).collect();
    assert_eq!(
        pixels,
        [
            vec![76, 29],
            vec![150, 200],
            vec![128, 255],
            vec![64, 150],
            vec![90, 29],
            vec![0, 255],
            vec![33, 44]
        ]
    );
}

#[test]
fn a_differently_sized_frame_names_the_file_and_both_sizes() {
    let dir = scratch("size");
    write_grey(&dir, "frame_1.png", 0);
    write_png(
        &dir.join("frame_2.png"),
        5,
        3,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &[0; 15],
    );
    let mut source = FootageSource::open(&dir, &options(30.0)).unwrap();
    let mut frame = Frame::new(4, 3);
    assert!(source.read_frame(&mut frame).unwrap());
    let err = source.read_frame(&mut frame).unwrap_err();
    assert!(matches!(
        err,
        FootageError::SizeMismatch {
            width_px: 5,
            height_px: 3,
            want_width_px: 4,
            want_height_px: 3,
            ..
        }
    ));
    let message = err.to_string();
    for part in ["frame_2.png", "5x3", "frame_1.png", "4x3"] {
        assert!(message.contains(part), "{message}");
    }
}

#[test]
fn an_empty_folder_or_one_without_images_is_an_error() {
    let dir = scratch("empty");
    let err = FootageSource::open(&dir, &options(30.0)).unwrap_err();
    assert!(matches!(err, FootageError::EmptyFolder { .. }), "{err}");
    assert!(err.to_string().contains(".png"), "{err}");
    std::fs::write(dir.join("readme.md"), "no frames here").unwrap();
    let err = FootageSource::open(&dir, &options(30.0)).unwrap_err();
    assert!(matches!(err, FootageError::EmptyFolder { .. }), "{err}");
}

#[test]
fn corrupt_and_cut_off_images_are_errors_naming_the_file() {
    let dir = scratch("corrupt");
    write_grey(&dir, "frame_1.png", 0);
    write_grey(&dir, "frame_3.png", 2);
    let whole = std::fs::read(dir.join("frame_3.png")).unwrap();
    std::fs::write(dir.join("frame_2.png"), b"\x89PNG\r\n\x1a\n but then garbage").unwrap();
    std::fs::write(dir.join("frame_3.png"), &whole[..whole.len() - 20]).unwrap();
    let mut source = FootageSource::open(&dir, &options(30.0)).unwrap();
    let mut frame = Frame::new(4, 3);
    assert!(source.read_frame(&mut frame).unwrap());
    let err = source.read_frame(&mut frame).unwrap_err();
    assert!(matches!(err, FootageError::Decode { format: "PNG", .. }), "{err}");
    assert!(err.to_string().contains("frame_2.png"), "{err}");
    // The loop's view of the same failure: a device error with the message.
    let dir = scratch("cut");
    write_grey(&dir, "a_1.png", 0);
    std::fs::write(dir.join("a_2.png"), &whole[..whole.len() - 20]).unwrap();
    let mut source = FootageSource::open(&dir, &options(30.0)).unwrap();
    source.next_frame(&mut frame).unwrap();
    match source.next_frame(&mut frame) {
        Err(HalError::Device { message, .. }) => assert!(message.contains("a_2.png"), "{message}"),
        other => panic!("expected a device error, got {other:?}"),
    }
    // A corrupt first image fails at open, where its size is read.
    let dir = scratch("corrupt-first");
    std::fs::write(dir.join("frame_1.png"), b"not a png at all").unwrap();
    let err = FootageSource::open(&dir, &options(30.0)).unwrap_err();
    assert!(matches!(err, FootageError::Decode { .. }), "{err}");
}

#[test]
fn options_are_checked_before_anything_is_read() {
    let missing = Path::new("/nonexistent/walkertrack/footage");
    for fps in [0.0, -30.0, f64::NAN, f64::INFINITY] {
        let err = FootageSource::open(missing, &options(fps)).unwrap_err();
        assert!(
            matches!(err, FootageError::InvalidOption { field: "fps", .. }),
            "{fps}: {err}"
        );
    }
    for exposure_s in [-0.001, f64::NAN] {
        let bad = SourceOptions {
            exposure_s,
            ..options(30.0)
        };
        let err = FootageSource::open(missing, &bad).unwrap_err();
        assert!(
            matches!(
                err,
                FootageError::InvalidOption {
                    field: "exposure_s",
                    ..
                }
            ),
            "{err}"
        );
    }
    let err = FootageSource::open(missing, &options(30.0)).unwrap_err();
    assert!(matches!(err, FootageError::NotFound { .. }), "{err}");
    // Images carry no rate: it must be given.
    let dir = scratch("no-fps");
    write_grey(&dir, "frame_1.png", 0);
    let err = FootageSource::open(&dir, &SourceOptions::default()).unwrap_err();
    assert!(matches!(err, FootageError::FpsRequired { .. }), "{err}");
    assert!(err.to_string().contains("--fps"), "{err}");
}

#[test]
fn a_wrong_frame_buffer_is_refused() {
    let dir = scratch("buffer");
    write_grey(&dir, "frame_1.png", 0);
    let mut source = FootageSource::open(&dir, &options(30.0)).unwrap();
    let mut frame = Frame::new(3, 4);
    assert!(matches!(
        source.next_frame(&mut frame),
        Err(HalError::FrameSize {
            got_width: 3,
            got_height: 4,
            want_width: 4,
            want_height: 3
        })
    ));
}

#[test]
fn jpegs_grey_and_progressive_colour_decode_to_their_luma() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let dir = scratch("jpeg");
    // Natural order puts frame_2 (colour) after frame_1 (grey).
    std::fs::copy(data.join("grey_gradient_16x8.jpg"), dir.join("frame_1.jpg")).unwrap();
    std::fs::copy(data.join("colour_progressive_16x8.jpg"), dir.join("frame_2.JPEG")).unwrap();
    let frames = read_all(&dir, &options(25.0)).unwrap();
    assert_eq!(frames.len(), 2);
    // The grey file was made from 16 u + 2 v; quality 100 keeps it within 2.
    for (i, &value) in frames[0].pixels.iter().enumerate() {
        let (u, v) = (i % 16, i / 16);
        let made = (16 * u + 2 * v) as i32;
        assert!(
            (i32::from(value) - made).abs() <= 2,
            "({u}, {v}): {value} vs {made}"
        );
    }
    // Left block (200, 40, 40), right block (40, 40, 200): luma 87.8 and 58.2.
    for (i, &value) in frames[1].pixels.iter().enumerate() {
        let want = if i % 16 < 8 { 88 } else { 58 };
        assert!(
            (i32::from(value) - want).abs() <= 2,
            "pixel {i}: {value} vs {want}"
        );
    }
}

#[test]
fn a_jpeg_of_another_size_than_the_pngs_is_refused() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let dir = scratch("jpeg-size");
    write_grey(&dir, "frame_1.png", 0);
    std::fs::copy(data.join("grey_gradient_16x8.jpg"), dir.join("frame_2.jpg")).unwrap();
    std::fs::write(dir.join("frame_3.jpg"), b"\xff\xd8\xff garbage").unwrap();
    let mut source = FootageSource::open(&dir, &options(30.0)).unwrap();
    let mut frame = Frame::new(4, 3);
    assert!(source.read_frame(&mut frame).unwrap());
    let err = source.read_frame(&mut frame).unwrap_err();
    assert!(err.to_string().contains("16x8"), "{err}");
    // A corrupt JPEG as the first image.
    let dir = scratch("jpeg-corrupt");
    std::fs::write(dir.join("frame_1.jpg"), b"\xff\xd8\xff garbage").unwrap();
    let err = FootageSource::open(&dir, &options(30.0)).unwrap_err();
    assert!(
        matches!(err, FootageError::Decode { format: "JPEG", .. }),
        "{err}"
    );
}
