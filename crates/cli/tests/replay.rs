//! `walkertrack replay`: the fourth world. A simulated run's recording
//! played back through the real-time tracker reproduces its decisions
//! exactly, frame by frame (the same detections, modes and commands: the
//! same `log.csv`, byte for byte), as copper-rs checks a record against its
//! resimulation; and a `[tracker]` table over the recorded settings changes
//! them, said in `replay.json`.

mod common;
use common::{json_file, ok, s, scratch, walkertrack};

#[test]
fn replaying_a_simulated_run_reproduces_its_decisions_frame_by_frame() {
    let dir = scratch("replay");
    let run = dir.join("run");
    // With --acquire: the replay goes through frame differencing too.
    ok(&walkertrack(&[
        "simulate",
        "--scenario",
        "atta",
        "--seed",
        "3",
        "--duration",
        "12",
        "--acquire",
        "--quiet",
        "--out",
        s(&run),
    ]));
    let again = dir.join("again");
    let recording = run.join("recording.mcap");
    // No --acquire: the replay starts as the recording says its run did.
    ok(&walkertrack(&["replay", s(&recording), "--out", s(&again)]));
    let summary = json_file(&again.join("replay.json"));
    assert_eq!(summary["frames"], 360, "{summary:#}");
    assert_eq!(summary["compared"], 360, "{summary:#}");
    assert_eq!(summary["differing"], 0, "{summary:#}");
    let simulated = std::fs::read_to_string(run.join("log.csv")).unwrap();
    let replayed = std::fs::read_to_string(again.join("log.csv")).unwrap();
    assert_eq!(simulated.lines().count(), 361);
    for (k, (a, b)) in simulated.lines().zip(replayed.lines()).enumerate() {
        assert_eq!(a, b, "row {k} differs");
    }

    // Other settings decide otherwise, and say where first.
    let config = dir.join("tuned.toml");
    std::fs::write(
        &config,
        "[tracker.zones]\ninner = { fraction = 0.1 }\nmiddle = { fraction = 0.2 }\n",
    )
    .unwrap();
    let tuned = dir.join("tuned");
    ok(&walkertrack(&[
        "replay",
        s(&recording),
        "--acquire",
        "--config",
        s(&config),
        "--out",
        s(&tuned),
    ]));
    let summary = json_file(&tuned.join("replay.json"));
    assert!(summary["differing"].as_u64().unwrap() > 0, "{summary:#}");
    assert!(
        summary["first_difference"]
            .as_str()
            .unwrap()
            .starts_with("frame "),
        "{summary:#}"
    );

    // A bad key of the config is refused at its line.
    std::fs::write(&config, "[tracker]\nlatency = 1\n").unwrap();
    let o = walkertrack(&[
        "replay",
        s(&recording),
        "--config",
        s(&config),
        "--out",
        s(&dir.join("bad")),
    ]);
    assert!(!o.status.success());
    let e = common::stderr(&o);
    assert!(e.contains("tuned.toml:2: tracker.latency"), "{e}");
}
