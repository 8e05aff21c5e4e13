//! Odometry throughput: one update per encoder reading must cost far less
//! than the 10 ms control period; the target is at least 10^7 updates per
//! second on one core. All three benchmarks drive the same motion so that
//! their figures compare.

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use geometry::Pose2;
use robot::{DiffDrive, Odometry, OdometryMethod};

fn main() {
    divan::main();
}

/// Updates per benchmark iteration.
const UPDATES: usize = 1000;

/// Tick deltas of a robot driving a gentle, varying curve (a few ticks per wheel
/// per update, as at 100 Hz and 0.1 m/s).
fn tick_deltas() -> Vec<(i64, i64)> {
    (0..UPDATES)
        .map(|k| (3 + (k % 5) as i64, 2 + (k % 7) as i64))
        .collect()
}

fn odometry(method: OdometryMethod) -> Odometry {
    Odometry::new(DiffDrive::default(), Pose2::IDENTITY, method)
}

fn bench_ticks(bencher: Bencher, method: OdometryMethod) {
    let deltas = tick_deltas();
    let mut odo = odometry(method);
    bencher.counter(ItemsCount::new(UPDATES)).bench_local(|| {
        for &(right, left) in &deltas {
            odo.update_ticks(black_box(right), black_box(left));
        }
        black_box(odo.pose())
    });
}

#[divan::bench]
fn update_ticks_runge_kutta2(bencher: Bencher) {
    bench_ticks(bencher, OdometryMethod::RungeKutta2);
}

#[divan::bench]
fn update_ticks_exact_arc(bencher: Bencher) {
    bench_ticks(bencher, OdometryMethod::ExactArc);
}

#[divan::bench]
fn update_angles_exact_arc(bencher: Bencher) {
    let rad_per_tick = DiffDrive::default().rad_per_tick();
    let angles: Vec<(f64, f64)> = tick_deltas()
        .into_iter()
        .map(|(r, l)| (r as f64 * rad_per_tick, l as f64 * rad_per_tick))
        .collect();
    let mut odo = odometry(OdometryMethod::ExactArc);
    bencher.counter(ItemsCount::new(UPDATES)).bench_local(|| {
        for &(right, left) in &angles {
            odo.update_angles(black_box(right), black_box(left));
        }
        black_box(odo.pose())
    });
}
