#!/usr/bin/env python3
"""The tracking study of docs/tracking.md: how zone radii, latency and walker
speed trade off. Runs `walkertrack simulate` (release build) over a grid and
prints Markdown tables. Standard library only.

    cargo build --release
    python3 tools/tracking_study.py [--duration 60] [--seeds 1 2 3]
"""
import argparse
import json
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BINARY = ROOT / "target" / "release" / "walkertrack"

RADII = [(0.15, 0.4), (0.25, 0.6), (0.4, 0.8)]
LATENCIES_MS = [0, 50, 200]
SPEEDS = [0.02, 0.05, 0.10, 0.15, 0.20, 0.25, 0.30]


def config(inner, middle, latency_ms, speed):
    # Latency = camera delay (from exposure start) + command latency. "0" is
    # a 2 ms exposure delivered at once and acted on at once.
    if latency_ms == 0:
        exposure, delay, command = 0.002, 0.002, 0.0
    else:
        exposure, delay, command = 0.008, latency_ms / 1000 - 0.01, 0.01
    return f"""
[walker]
model = "crw"
speed_m_s = {speed}
pause_rate_per_s = 0.05

[sensor]
exposure_s = {exposure}
delay_s = {delay}

[robot]
command_latency_s = {command}

[tracker.zones]
inner = {{ fraction = {inner} }}
middle = {{ fraction = {middle} }}
"""


def run(tmp, duration, seed, inner, middle, latency_ms, speed):
    name = f"r{inner}-{middle}-l{latency_ms}-v{speed}-s{seed}"
    cfg = Path(tmp) / f"{name}.toml"
    cfg.write_text(config(inner, middle, latency_ms, speed))
    out = Path(tmp) / name
    subprocess.run(
        [str(BINARY), "simulate", "--scenario", "atta", "--seed", str(seed), "--duration", str(duration),
         "--config", str(cfg), "--out", str(out), "--quiet"],
        check=True, capture_output=True)
    return json.loads((out / "summary.json").read_text())


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for inner, middle in RADII:
            print(f"\n### Zones: inner {inner}, middle {middle} (fractions of 256 px)\n")
            print("| walker speed (m/s) | " + " | ".join(f"latency {l} ms: lost frames (max off-centre px)" for l in LATENCIES_MS) + " |")
            print("|---|" + "---|" * len(LATENCIES_MS))
            for speed in SPEEDS:
                cells = []
                for latency in LATENCIES_MS:
                    runs = [run(tmp, args.duration, s, inner, middle, latency, speed) for s in args.seeds]
                    lost = sum(r["lost_frames"] for r in runs)
                    worst = max(r["max_offcentre_px"] for r in runs)
                    cells.append(f"{lost} ({worst:.0f})")
                print(f"| {speed:.2f} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
