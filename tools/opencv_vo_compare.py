#!/usr/bin/env python3
"""Peer comparison for monocular visual odometry: OpenCV's usual pipeline
(goodFeaturesToTrack + pyramidal Lucas-Kanade + estimateAffinePartial2D
with RANSAC) on the frame pairs of a simulated sequence, against the
simulator's truth; the same frames as walkertrack's `vo_frames` example,
which prints walkertrack's figures for them.

Per consecutive pair (k, k+1): corners in frame k (maxCorners 300, quality
0.01, min distance 16 px, block 7), tracked into frame k+1 (21 x 21 window,
4 levels, 30 iterations or 0.01 px), a partial affine (similarity) fitted by
RANSAC with a 1 px threshold, mapping frame k+1's pixels to frame k's. Error
of a step: where it puts frame k+1's centre in frame k, against the truth.
Drift: the steps chained (scale normalised to 1) from the first frame to the
last, final camera position error over the true camera path.

Timing: single-threaded (cv2.setNumThreads(1)), perf_counter_ns around the
three calls on already decoded arrays, garbage collector off; the median.

Set-up and run (from the repository root):

    cargo run --release -p walkertrack-vision --example vo_frames -- /tmp/vo_frames 600
    .venv/bin/python tools/opencv_vo_compare.py --frames-dir /tmp/vo_frames
"""
import argparse
import csv
import gc
import math
import time
from pathlib import Path

import cv2
import numpy as np

M_PER_PX = math.sqrt(0.1054) / 512.0
CENTRE = 255.5


def pose_between(a, b):
    """b in a's frame, poses (x, y, theta)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    c, s = math.cos(a[2]), math.sin(a[2])
    return (c * dx + s * dy, -s * dx + c * dy, b[2] - a[2])


def pose_to_pixel_motion(rel):
    """3x3 matrix: later-frame pixels to earlier-frame pixels (the
    convention of walkertrack's `pose_to_pixel_motion`)."""
    phi = -rel[2]
    c, s = math.cos(phi), math.sin(phi)
    centre = np.array([CENTRE, CENTRE])
    mapped = np.array([rel[0] / M_PER_PX + CENTRE, -rel[1] / M_PER_PX + CENTRE])
    t = mapped - np.array([[c, -s], [s, c]]) @ centre
    return np.array([[c, -s, t[0]], [s, c, t[1]], [0.0, 0.0, 1.0]])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames-dir", required=True)
    args = parser.parse_args()
    cv2.setNumThreads(1)
    with open(Path(args.frames_dir) / "truth.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    poses = [(float(r["camera_x"]), float(r["camera_y"]), float(r["camera_theta"])) for r in rows]
    frames = [cv2.imread(str(Path(args.frames_dir) / f"frame_{k:06d}.pgm"), cv2.IMREAD_UNCHANGED) for k in range(len(rows))]
    assert all(f is not None and f.shape == (512, 512) for f in frames)

    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
    times, errors, failed = [], [], 0
    chain = np.eye(3)
    centre = np.array([CENTRE, CENTRE, 1.0])
    gc.disable()
    for k in range(len(frames) - 1):
        prev, cur = frames[k], frames[k + 1]
        t0 = time.perf_counter_ns()
        pts = cv2.goodFeaturesToTrack(prev, maxCorners=300, qualityLevel=0.01, minDistance=16, blockSize=7)
        nxt, status, _ = cv2.calcOpticalFlowPyrLK(prev, cur, pts, None, winSize=(21, 21), maxLevel=3, criteria=criteria)
        ok = status.ravel() == 1
        m, _ = cv2.estimateAffinePartial2D(nxt[ok], pts[ok], method=cv2.RANSAC, ransacReprojThreshold=1.0)
        times.append((time.perf_counter_ns() - t0) / 1e3)
        if m is None:
            failed += 1
            continue
        step = np.vstack([m, [0.0, 0.0, 1.0]])
        truth = pose_to_pixel_motion(pose_between(poses[k], poses[k + 1]))
        errors.append(float(np.linalg.norm((step @ centre - truth @ centre)[:2])))
        scale = math.hypot(step[0, 0], step[1, 0])
        rigid = step.copy()
        rigid[:2, :2] /= scale
        chain = chain @ rigid
    gc.enable()
    path_m = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(poses, poses[1:]))
    truth_rel = pose_between(poses[0], poses[-1])
    end_px = chain @ centre
    est = ((end_px[0] - CENTRE) * M_PER_PX, -(end_px[1] - CENTRE) * M_PER_PX)
    drift = 100.0 * math.hypot(est[0] - truth_rel[0], est[1] - truth_rel[1]) / path_m
    print(
        f"OpenCV {cv2.__version__} pairs: median {np.median(times):.0f} us/pair, "
        f"median step error {np.median(errors):.4f} px, {failed} failed; chained drift {drift:.3f} % of {path_m:.2f} m"
    )


if __name__ == "__main__":
    main()
