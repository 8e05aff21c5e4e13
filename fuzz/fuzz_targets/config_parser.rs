//! Fuzz target: the configuration parsers on arbitrary text: a scenario's
//! overrides (with its `[tracker]` table), and `robot.toml`. Whatever the
//! text: an error naming its file, or a configuration that validates.

#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(base) = sim::Scenario::named("atta") else { return };
    match sim::Scenario::from_overrides(base, &text, Path::new("fuzz.toml"), &["tracker"]) {
        Ok(scenario) => {
            assert!(scenario.validate().is_ok());
            let path = std::env::temp_dir().join(format!("walkertrack-fuzz-{}-config.toml", std::process::id()));
            if std::fs::write(&path, data).is_ok() {
                if let Ok(params) = experiment::tracker_params(&scenario, Some(&path)) {
                    assert!(params.validate().is_ok());
                }
                let _ = std::fs::remove_file(&path);
            }
        }
        Err(e) => assert!(e.to_string().contains("fuzz.toml"), "{e}"),
    }
    if let Err(e) = calibration::RobotConfig::parse(&text, Path::new("robot.toml")) {
        let _ = e.to_string();
    }
});
