//! Fuzz target: the recording reader on arbitrary bytes. Whatever the
//! bytes, opening, verifying, reading every frame, inspecting and
//! recovering must return (a value or an error), never panic, hang or
//! allocate without bound; and a recovered file must read back sound.

#![no_main]

use std::path::PathBuf;

use libfuzzer_sys::fuzz_target;

fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("walkertrack-fuzz-{}-{name}", std::process::id()))
}

fuzz_target!(|data: &[u8]| {
    let input = scratch("in.mcap");
    let output = scratch("out.mcap");
    if std::fs::write(&input, data).is_err() {
        return;
    }
    if let Ok(mut recording) = recording::Recording::open(&input) {
        if let Ok(frames) = recording.frames() {
            for frame in frames.take(1000) {
                let _ = frame;
            }
        }
        if recording.verify().is_ok() {
            let _ = recording::Inspection::of(&recording);
            let _ = recording.damaged_frames();
            if let Ok(frames) = recording.frames() {
                // Errors are fine (a chunk without a checksum is kept
                // unchecked); a panic is not.
                for frame in frames.take(1000) {
                    let _ = frame;
                }
            }
        }
    }
    let _ = std::fs::remove_file(&output);
    if let Ok(report) = recording::recover(&input, &output, true) {
        let clean = recording::Recording::open_verified(&output).expect("a recovered file opens");
        assert_eq!(clean.frame_count(), report.frames);
        assert!(clean.recovery().problem.is_none(), "{:?}", clean.recovery());
    }
    let _ = std::fs::remove_file(&output);
});
