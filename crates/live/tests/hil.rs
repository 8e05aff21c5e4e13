//! The station against a run in the loop: the motor board's firmware in
//! simavr drives the simulated robot (`walkertrack robot --hil atta
//! --serve`). The board shows as linked with fresh telemetry, the page's
//! arm enables the wheels (the board's duties move), its stop ends the run
//! cleanly with the wheels told within 250 ms, on `/events` with its source.
//!
//! Skipped, saying so, where the harness is not built (`firmware/ci.sh`);
//! `WALKERTRACK_REQUIRE_SIMAVR` makes that a failure, as in CI.

mod common;

use std::sync::atomic::AtomicBool;
use std::time::Duration;

use common::{http, next_image, viewer, wait_status};
use experiment::robot_run::{run_robot, Arming, Controls, LiveControls, SafetyParams, StopReason};

const TOKEN: &str = "hil-token-0123456789abcdef";

#[test]
fn a_run_in_the_loop_is_armed_and_stopped_from_the_station() {
    let (harness, firmware) = motor::simavr::default_paths();
    if !(harness.exists() && firmware.exists()) {
        assert!(
            std::env::var_os("WALKERTRACK_REQUIRE_SIMAVR").is_none(),
            "the simavr harness is required but missing: {}",
            harness.display()
        );
        eprintln!("skipped: the simavr harness is not built; run firmware/ci.sh first");
        return;
    }
    let dir = common::scratch("hil");
    let mut scenario = sim::Scenario::named("atta").unwrap();
    scenario.duration_s = 40.0;
    let experiment::world::InTheLoop {
        board_process,
        assembly:
            experiment::world::Assembly {
                mut world,
                mut tracker,
                metadata,
            },
    } = experiment::world::in_the_loop(&scenario, &harness, &firmware).unwrap();
    let path = dir.join(experiment::RECORDING_FILE);
    let writer = recording::RecordingWriter::create(&path, &metadata, Default::default()).unwrap();
    let (station, link) = common::station(TOKEN, Some(&dir), |_| {});
    link.describe(&metadata, recording::SIMULATION_EPOCH_NS);
    let addr = station.addr();
    let outcome = std::thread::scope(|scope| {
        let run = scope.spawn(move || {
            let stop = AtomicBool::new(false);
            let go = AtomicBool::new(false);
            let truth = |w: &experiment::hil::HilWorld| w.truth();
            let board = |w: &experiment::hil::HilWorld| {
                experiment::live::board_status(w.board(), hal::Clock::now_s(w))
            };
            let controls = Controls {
                stop: &stop,
                go: &go,
                truth: Some(&truth),
                live: Some(LiveControls {
                    link: &link,
                    board: Some(&board),
                }),
            };
            run_robot(
                &mut world,
                &mut tracker,
                writer,
                Arming::Operator,
                SafetyParams::default(),
                controls,
            )
        });
        let waiting = wait_status(addr, TOKEN, Duration::from_secs(30), |s| {
            s["frames"].as_u64() > Some(10)
        });
        assert_eq!(waiting["state"], "waiting", "{waiting}");
        assert_eq!(waiting["board"]["linked"], true, "{waiting}");
        assert!(
            waiting["board"]["telemetry_age_s"].as_f64().unwrap() < 0.25,
            "{waiting}"
        );
        assert!(waiting["recording_bytes"].as_u64().is_some());
        let mut socket = viewer(addr, TOKEN);
        let mut texts = Vec::new();
        let image = next_image(&mut socket, &mut texts);
        assert_eq!(image.meta["status"]["board"]["linked"], true);

        assert_eq!(http(addr, "POST", "/api/arm", Some(TOKEN), "").status, 200);
        wait_status(addr, TOKEN, Duration::from_secs(10), |s| s["state"] == "tracking");
        // Some driving, then the operator's clean stop.
        std::thread::sleep(Duration::from_secs(3));
        let stop = http(addr, "POST", "/api/stop", Some(TOKEN), "");
        assert_eq!(stop.status, 200, "{stop:?}");
        println!("stop: {}", stop.json()["message"]);
        let outcome = run.join().unwrap().unwrap();
        // The state may read stopped a moment before the hub has the stop's reason.
        let stopped = wait_status(addr, TOKEN, Duration::from_secs(5), |s| {
            s["state"] == "stopped" && !s["stop_reason"].is_null()
        });
        assert_eq!(stopped["stop_reason"]["kind"], "operator_stop", "{stopped}");
        outcome
    });
    drop(board_process);
    assert!(
        matches!(&outcome.stop, StopReason::OperatorStop { source } if source.contains("POST /api/stop")),
        "{outcome:?}"
    );
    assert!(outcome.armed_at_s.is_some());
    let recording = recording::Recording::open(&path).unwrap();
    assert!(!recording.recovery().truncated);
    let events: Vec<_> = recording
        .frames()
        .unwrap()
        .flat_map(|f| f.unwrap().events)
        .collect();
    let kinds: Vec<&str> = events.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds, ["operator_arm", "armed", "operator_stop"], "{events:?}");
    let message = &events[2].message;
    let latency_ms: f64 = message
        .split(" ms after")
        .next()
        .and_then(|m| m.rsplit(' ').next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("no latency in {message}"));
    assert!(latency_ms < 250.0, "{message}");
}
