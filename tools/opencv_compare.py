#!/usr/bin/env python3
"""Peer comparison: the real-time tracker's per-frame vision work done with
OpenCV (and, for reference, yupi's tracking algorithms) on simulated frames.

What it measures, on the frames of a `walkertrack sim-frames` folder whose
true walker pixel lies at least --margin px inside the 512 x 512 image:

1. ROI detection, the way the Rust tracker does it: a --roi (and 1.5 x --roi)
   square ROI centred on the rounded truth pixel plus a seeded pseudo-random
   offset of up to +-8 px; Otsu threshold (THRESH_BINARY_INV | THRESH_OTSU) on
   the ROI; connectedComponentsWithStats (8-connected); the component with
   area in [15, 600] nearest the ROI centre; its centroid weighted by
   (Otsu threshold - grey), clipped at 0, via cv2.moments on the component's
   bounding box. Accuracy against truth.csv, time per detection, time per
   stage; variants with the labelling done by CCL_BBDT (3x faster than the
   default labeller of OpenCV 5's connectedComponentsWithStats) and by
   findContours.
2. Acquisition over the whole frame: absdiff against a reference frame
   (frame 0), fixed threshold, connectedComponentsWithStats (or CCL_BBDT, or
   findContours), the largest component with area in [15, 600]. Time per
   frame; where the camera has not moved since the reference (and the walker
   has left its reference position), accuracy too.
3. yupi.tracking algorithms called directly on in-memory numpy frames
   (ColorMatching and TemplateMatching inside the same ROIs,
   BackgroundSubtraction over the whole frame).

Timing: single-threaded (cv2.setNumThreads(1)), time.perf_counter_ns around
each call on an already decoded array (PNG decoding excluded), --repeat
(ROI) or --acq-repeat (whole frame) calls per frame after one warm-up call, garbage collector off; the median (and 90th
percentile) of all calls. The times include the Python call overhead of the
cv2/numpy functions, which is what a Python user of OpenCV pays.

Set-up (from the repository root):

    python3 -m venv .venv && .venv/bin/pip install opencv-python-headless yupi numpy
    cargo build --release -p walkertrack
    ./target/release/walkertrack sim-frames --scenario atta --frames 300 --out /tmp/cmp_atta --overwrite
    .venv/bin/python tools/opencv_compare.py --frames-dir /tmp/cmp_atta --roi 64 --repeat 200

(yupi depends on `opencv-python`, so pip installs it beside
`opencv-python-headless`; both ship the same `cv2` module.)
"""
import argparse
import csv
import gc
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

import cv2
import numpy as np

IMAGE_SIZE = 512
AREA_MIN, AREA_MAX = 15, 600
MAX_OFFSET_PX = 8


# --------------------------------------------------------------------------
# Data


def load(frames_dir, margin):
    """The frames whose truth pixel is >= margin px inside the image: list of
    dicts with the decoded frame, truth (u, v) and camera pose."""
    with open(Path(frames_dir) / "truth.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    frames = []
    for r in rows:
        u, v = float(r["walker_u"]), float(r["walker_v"])
        inside = margin <= u <= IMAGE_SIZE - 1 - margin and margin <= v <= IMAGE_SIZE - 1 - margin
        k = int(r["frame"])
        path = Path(frames_dir) / f"frame_{k:06d}.png"
        if not inside or not path.exists():
            continue
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        assert img is not None and img.dtype == np.uint8 and img.shape == (IMAGE_SIZE, IMAGE_SIZE), path
        pose = (r["camera_x"], r["camera_y"], r["camera_theta"])
        heading = float(r["walker_heading"]) - float(r["camera_theta"])
        frames.append({"k": k, "img": img, "truth": np.array([u, v]), "pose": pose, "heading": heading})
    first = rows[0]
    ref_path = Path(frames_dir) / f"frame_{int(first['frame']):06d}.png"
    reference = {
        "img": cv2.imread(str(ref_path), cv2.IMREAD_UNCHANGED),
        "truth": np.array([float(first["walker_u"]), float(first["walker_v"])]),
        "pose": (first["camera_x"], first["camera_y"], first["camera_theta"]),
        "k": int(first["frame"]),
    }
    return frames, reference


def roi_bounds(centre, size):
    """Square ROI of side `size` whose centre pixel is `centre` (integers),
    clipped to the image: (x0, x1, y0, y1), x1/y1 exclusive."""
    cx, cy = centre
    x0, y0 = cx - size // 2, cy - size // 2
    x0c, y0c = max(x0, 0), max(y0, 0)
    x1c, y1c = min(x0 + size, IMAGE_SIZE), min(y0 + size, IMAGE_SIZE)
    return x0c, x1c, y0c, y1c


# --------------------------------------------------------------------------
# The methods


def otsu_cc_detect(img, bounds, expected):
    """Otsu + connected components + nearest component + weighted centroid.
    Returns (u, v) in image pixels or None."""
    x0, x1, y0, y1 = bounds
    roi = img[y0:y1, x0:x1]
    t, binary = cv2.threshold(roi, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    cc = cv2.connectedComponentsWithStats(binary, connectivity=8)
    return select_and_centroid(roi, t, cc, bounds, expected)


def otsu_cc_bbdt_detect(img, bounds, expected):
    """otsu_cc_detect with the labelling algorithm chosen explicitly (BBDT,
    Grana et al.) instead of the default (Spaghetti in OpenCV 5)."""
    x0, x1, y0, y1 = bounds
    roi = img[y0:y1, x0:x1]
    t, binary = cv2.threshold(roi, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    cc = cv2.connectedComponentsWithStatsWithAlgorithm(binary, 8, cv2.CV_32S, cv2.CCL_BBDT)
    return select_and_centroid(roi, t, cc, bounds, expected)


def otsu_contours_detect(img, bounds, expected):
    """Otsu + findContours (external) + nearest blob + weighted centroid.
    A contour's pixel count is taken as polygon area + len/2 + 1 (Pick),
    its position for the choice as the polygon's centroid; the weights are
    those of otsu_cc_detect over the filled contour."""
    x0, x1, y0, y1 = bounds
    roi = img[y0:y1, x0:x1]
    t, binary = cv2.threshold(roi, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    ex, ey = expected
    best, best_d2 = None, np.inf
    for c in contours:
        if len(c) < 4:
            continue
        m = cv2.moments(c)
        if not AREA_MIN <= m["m00"] + 0.5 * len(c) + 1 <= AREA_MAX or m["m00"] <= 0:
            continue
        d2 = (m["m10"] / m["m00"] - ex) ** 2 + (m["m01"] / m["m00"] - ey) ** 2
        if d2 < best_d2:
            best, best_d2 = c, d2
    if best is None:
        return None
    x, y, w, h = cv2.boundingRect(best)
    mask = np.zeros((h, w), np.uint8)
    cv2.drawContours(mask, [best], -1, 1, thickness=cv2.FILLED, offset=(-x, -y))
    sub = roi[y:y + h, x:x + w]
    weights = np.where(mask > 0, np.float32(t) - sub.astype(np.float32), np.float32(0))
    np.maximum(weights, 0, out=weights)
    m = cv2.moments(weights)
    if m["m00"] <= 0:
        return None
    return x0 + x + m["m10"] / m["m00"], y0 + y + m["m01"] / m["m00"]


def select_and_centroid(roi, t, cc, bounds, expected):
    """The component with area in [15, 600] nearest `expected` (ROI
    coordinates), and its centroid weighted by max(t - grey, 0)."""
    n, labels, stats, centroids = cc
    if n < 2:
        return None
    areas = stats[1:, cv2.CC_STAT_AREA]
    ok = (areas >= AREA_MIN) & (areas <= AREA_MAX)
    if not ok.any():
        return None
    d2 = ((centroids[1:] - expected) ** 2).sum(axis=1)
    d2[~ok] = np.inf
    k = int(np.argmin(d2)) + 1
    x, y, w, h = stats[k, :4]
    sub = roi[y:y + h, x:x + w]
    weights = np.where(labels[y:y + h, x:x + w] == k, np.float32(t) - sub.astype(np.float32), np.float32(0))
    np.maximum(weights, 0, out=weights)
    m = cv2.moments(weights)
    if m["m00"] <= 0:
        return None
    return bounds[0] + x + m["m10"] / m["m00"], bounds[2] + y + m["m01"] / m["m00"]


def roi_stage_calls(calls):
    """Per call: the inputs of each stage of otsu_cc_detect, precomputed, so
    that each stage can be timed on its own."""
    otsu, cc, select = [], [], []
    for img, b, expected in calls:
        x0, x1, y0, y1 = b
        roi = img[y0:y1, x0:x1]
        t, binary = cv2.threshold(roi, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
        otsu.append((roi,))
        cc.append((binary,))
        select.append((roi, t, cv2.connectedComponentsWithStats(binary, connectivity=8), b, expected))
    return [
        ("cv2.threshold (Otsu)", lambda r: cv2.threshold(r, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU), otsu),
        ("cv2.connectedComponentsWithStats", lambda bi: cv2.connectedComponentsWithStats(bi, connectivity=8), cc),
        ("numpy selection + weighted cv2.moments", select_and_centroid, select),
    ]


def acquire(img, ref, thresh, signed=False, labeller="cc"):
    """Whole-frame acquisition: difference to the reference (absdiff, or
    ref - img saturated: darker only), fixed threshold, blobs; the largest
    with area in [15, 600]. labeller: "cc" (connectedComponentsWithStats,
    default algorithm), "bbdt" (the same with CCL_BBDT) or "contours"
    (findContours, external; area by Pick, polygon centroid). Returns
    (centroids of all candidates as an (n, 2) array, chosen (u, v) or None)."""
    diff = cv2.subtract(ref, img) if signed else cv2.absdiff(img, ref)
    _, binary = cv2.threshold(diff, thresh, 255, cv2.THRESH_BINARY)
    if labeller == "contours":
        contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cands, areas = [], []
        for c in contours:
            if len(c) < 4:
                continue
            m = cv2.moments(c)
            area = m["m00"] + 0.5 * len(c) + 1
            if m["m00"] > 0 and AREA_MIN <= area <= AREA_MAX:
                cands.append((m["m10"] / m["m00"], m["m01"] / m["m00"]))
                areas.append(area)
        cands = np.array(cands).reshape(-1, 2)
        return cands, (tuple(cands[int(np.argmax(areas))]) if areas else None)
    if labeller == "bbdt":
        n, labels, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(binary, 8, cv2.CV_32S,
                                                                                     cv2.CCL_BBDT)
    else:
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    ok = (areas >= AREA_MIN) & (areas <= AREA_MAX)
    if not ok.any():
        return centroids[1:][ok], None
    k = int(np.argmax(np.where(ok, areas, -1))) + 1
    return centroids[1:][ok], (centroids[k, 0], centroids[k, 1])


# --------------------------------------------------------------------------
# Timing and statistics


def time_calls(fn, args_list, repeat):
    """Per-call times (ns) of fn(*args) over args_list, `repeat` calls each
    after one warm-up call."""
    clock = time.perf_counter_ns
    out = np.empty(len(args_list) * repeat, dtype=np.int64)
    i = 0
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for args in args_list:
            fn(*args)
            for _ in range(repeat):
                t0 = clock()
                fn(*args)
                out[i] = clock() - t0
                i += 1
    finally:
        if gc_was:
            gc.enable()
    return out


def clock_floor(repeat):
    """Median of two back-to-back perf_counter_ns calls around a no-op call."""
    def noop(a, b, c):
        return None
    return float(np.median(time_calls(noop, [(None, None, None)] * 50, repeat)))


def accuracy(estimates, truths, headings=None):
    """Stats of |estimate - truth| over detections; misses count against the
    <=0.5 px fraction. With headings (rad, image), also the mean and sd of
    the error along and across the walker's body axis, over errors <= 3 px."""
    pairs = [(np.subtract(e, t), i) for i, (e, t) in enumerate(zip(estimates, truths)) if e is not None]
    n = len(estimates)
    if not pairs:
        return {"n": n, "found": 0, "mean": None, "p95": None, "max": None, "within": 0.0, "axis": None}
    vecs = np.array([d for d, _ in pairs])
    errs = np.hypot(vecs[:, 0], vecs[:, 1])
    axis = None
    if headings is not None:
        h = np.array([headings[i] for _, i in pairs])
        along = vecs[:, 0] * np.cos(h) - vecs[:, 1] * np.sin(h)
        across = vecs[:, 0] * np.sin(h) + vecs[:, 1] * np.cos(h)
        near = errs <= 3
        if near.any():
            axis = (along[near].mean(), along[near].std(), across[near].mean(), across[near].std(), int(near.sum()))
    return {"n": n, "found": len(errs), "mean": errs.mean(), "p95": np.percentile(errs, 95),
            "max": errs.max(), "within": float((errs <= 0.5).sum()) / n, "axis": axis}


def fmt(x, nd=2):
    return "-" if x is None else f"{x:.{nd}f}"


def row(method, times_ns, acc):
    timed = f"{len(times_ns)} calls" if times_ns is not None else "-"
    med = f"{np.median(times_ns) / 1000:.1f}" if times_ns is not None else "-"
    p90 = f"{np.percentile(times_ns, 90) / 1000:.1f}" if times_ns is not None else "-"
    if acc is None:
        return f"| {method} | {timed} | {med} | {p90} | - | - | - | - | - |"
    return (f"| {method} | {timed} | {med} | {p90} | {acc['found']}/{acc['n']} | "
            f"{fmt(acc['mean'])} | {fmt(acc['p95'])} | {fmt(acc['max'])} | {100 * acc['within']:.0f} % |")


HEADER = ("| method | timed | median µs | p90 µs | detected/scored | mean err px | p95 err px | max err px "
          "| ≤ 0.5 px |\n|---|---|---|---|---|---|---|---|---|")


# --------------------------------------------------------------------------
# Main


def versions():
    def dist(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return None
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    opencv_dists = ", ".join(f"{d} {dist(d)}" for d in
                             ("opencv-python", "opencv-python-headless", "opencv-contrib-python")
                             if dist(d))
    lines = [
        f"- Python {platform.python_version()} ({platform.python_implementation()}, {sys.platform})",
        f"- cv2 {cv2.__version__} (pip: {opencv_dists}); cv2.getNumThreads() = {cv2.getNumThreads()}, "
        f"useOptimized = {cv2.useOptimized()}",
        f"- numpy {np.__version__}",
        f"- yupi {dist('yupi') or 'not installed'}",
        f"- CPU: {cpu}",
    ]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames-dir", required=True, help="a `walkertrack sim-frames` output folder")
    ap.add_argument("--roi", type=int, default=64, help="ROI side (px); 1.5 x this is measured too")
    ap.add_argument("--repeat", type=int, default=200, help="timed calls per frame and method")
    ap.add_argument("--acq-repeat", type=int, default=20, help="timed calls per frame of the whole-frame methods")
    ap.add_argument("--margin", type=float, default=40, help="keep frames with the truth this far inside (px)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the ROI offsets")
    ap.add_argument("--acq-threshold", type=int, default=30, help="grey-level threshold of the frame difference")
    ap.add_argument("--yupi-dark", type=int, default=60, help="ColorMatching upper grey bound (walker ~28)")
    ap.add_argument("--no-yupi", action="store_true", help="skip the yupi rows")
    args = ap.parse_args()

    cv2.setNumThreads(1)
    frames, reference = load(args.frames_dir, args.margin)
    if not frames:
        sys.exit(f"no frame of {args.frames_dir} has its walker >= {args.margin} px inside the image")
    truths = [f["truth"] for f in frames]
    rng = np.random.default_rng(args.seed)
    offsets = rng.integers(-MAX_OFFSET_PX, MAX_OFFSET_PX + 1, size=(len(frames), 2))
    sizes = [args.roi, int(round(1.5 * args.roi))]

    yupi = None
    if not args.no_yupi:
        try:
            import yupi.tracking as yupi  # noqa: F811
        except ImportError as e:
            print(f"(yupi not importable: {e}; its rows are skipped)", file=sys.stderr)

    print(f"## {Path(args.frames_dir).name}: {len(frames)} frames (of those in truth.csv) with the walker "
          f">= {args.margin:g} px inside; frames {frames[0]['k']}..{frames[-1]['k']}\n")
    print(versions())
    print(f"\nclock floor (perf_counter_ns pair around a no-op Python call): {clock_floor(args.repeat) / 1000:.2f} µs;"
          f" timed calls per frame and method: {args.repeat} (ROI), {args.acq_repeat} (whole frame)\n")

    # ---- 1. ROI detection ------------------------------------------------
    print("### ROI detection (ROI centred on the rounded truth + seeded offset up to ±8 px)\n")
    print(HEADER)
    headings = [f["heading"] for f in frames]
    axis_notes = []
    bgr = [cv2.cvtColor(f["img"], cv2.COLOR_GRAY2BGR) for f in frames] if yupi else None
    for size in sizes:
        calls = []
        for f, off in zip(frames, offsets):
            centre = (int(round(f["truth"][0])) + int(off[0]), int(round(f["truth"][1])) + int(off[1]))
            b = roi_bounds(centre, size)
            expected = np.array([centre[0] - b[0], centre[1] - b[2]], dtype=np.float64)
            calls.append((f["img"], b, expected))
        for label, fn in (("CC", otsu_cc_detect), ("CC (CCL_BBDT)", otsu_cc_bbdt_detect),
                          ("findContours", otsu_contours_detect)):
            name = f"cv2 Otsu + {label} + weighted centroid, {size}x{size}"
            acc = accuracy([fn(*c) for c in calls], truths, headings)
            print(row(name, time_calls(fn, calls, args.repeat), acc))
            if acc["axis"] and fn is otsu_cc_detect:
                al, als, ac, acs, m = acc["axis"]
                axis_notes.append(f"- {name}: along the body axis {al:+.2f} ± {als:.2f} px, across "
                                  f"{ac:+.2f} ± {acs:.2f} px (mean ± sd of the {m} errors ≤ 3 px; + = ahead / left)")
            if fn is otsu_cc_detect:
                for stage, sfn, stage_calls in roi_stage_calls(calls):
                    print(row(f"  stage: {stage}, {size}x{size}", time_calls(sfn, stage_calls, args.repeat), None))

        if yupi:
            yb = [(bgr[i], (b[0], b[1], b[2], b[3])) for i, (_, b, _) in enumerate(calls)]

            def yupi_detect(alg, frame, bounds):
                _, c = alg.detect(frame, roi_bound=bounds)
                return None if c is None else (bounds[0] + c[0], bounds[2] + c[1])

            cm = yupi.ColorMatching(lower_bound=(0, 0, 0), upper_bound=3 * (args.yupi_dark,), color_space="BGR")
            acc = accuracy([yupi_detect(cm, *c) for c in yb], truths)
            t = time_calls(lambda fr, bd: cm.detect(fr, roi_bound=bd), yb, args.repeat)
            print(row(f"yupi ColorMatching (BGR ≤ {args.yupi_dark}), {size}x{size}", t, acc))

            # Template: 25 x 25 around the first kept frame's rounded truth.
            tu, tv = (int(round(x)) for x in frames[0]["truth"])
            template = bgr[0][tv - 12:tv + 13, tu - 12:tu + 13]
            tm = yupi.TemplateMatching(template, threshold=0.3)
            acc = accuracy([yupi_detect(tm, *c) for c in yb], truths)
            t = time_calls(lambda fr, bd: tm.detect(fr, roi_bound=bd), yb, args.repeat)
            print(row(f"yupi TemplateMatching (25x25 from frame {frames[0]['k']}, TM_CCOEFF_NORMED), {size}x{size}",
                      t, acc))
    if axis_notes:
        print("\nBias of the weighted centroid relative to truth.csv's walker point (body axis: image direction "
              "(cos h, −sin h), h = walker_heading − camera_theta):\n")
        print("\n".join(axis_notes))

    # ---- 2. Acquisition ----------------------------------------------------
    ref = reference["img"]
    still = [f for f in frames if f["pose"] == reference["pose"] and f["k"] != reference["k"]]
    apart = [f for f in still if np.hypot(*(f["truth"] - reference["truth"])) >= 20]
    thr = args.acq_threshold
    print(f"\n### Acquisition over the whole {IMAGE_SIZE}x{IMAGE_SIZE} frame (reference: frame {reference['k']}, "
          f"difference threshold {thr})\n")
    print(f"\"still\": the {len(still)} kept frames with the camera where it was at the reference; \"all\": all "
          f"{len(frames)} kept frames (once the camera moves the difference is the whole floor's texture). "
          f"Scored on the {len(apart)} still frames where the walker is >= 20 px from its reference position; "
          f"the blob is the largest one with area in [{AREA_MIN}, {AREA_MAX}] (\"oracle\": the candidate nearest "
          f"the truth), its position the binary centroid (polygon centroid for findContours).\n")
    print("| method | median µs still | p90 µs still | median µs all | p90 µs all | detected/scored | mean err px "
          "| p95 err px | max err px | ≤ 0.5 px |\n|---|---|---|---|---|---|---|---|---|---|")

    def acq_row(method, t_still, t_all, acc):
        def q(t, p):
            return "-" if t is None else f"{np.percentile(t, p) / 1000:.1f}"
        cells = [q(t_still, 50), q(t_still, 90), q(t_all, 50), q(t_all, 90)]
        if acc is None:
            cells += ["-"] * 5
        else:
            cells += [f"{acc['found']}/{acc['n']}", fmt(acc["mean"]), fmt(acc["p95"]), fmt(acc["max"]),
                      f"{100 * acc['within']:.0f} %"]
        return f"| {method} | " + " | ".join(cells) + " |"

    apart_truths = [f["truth"] for f in apart]
    variants = (("cv2.absdiff + threshold + CC", False, "cc"),
                ("cv2.absdiff + threshold + CC (CCL_BBDT)", False, "bbdt"),
                ("cv2.absdiff + threshold + findContours", False, "contours"),
                ("cv2.subtract(ref, frame) (darker only) + threshold + CC", True, "cc"))
    for name, signed, labeller in variants:
        fn = lambda img, s=signed, lab=labeller: acquire(img, ref, thr, s, lab)  # noqa: E731
        acc = accuracy([fn(f["img"])[1] for f in apart], apart_truths) if apart else None
        t_still = time_calls(fn, [(f["img"],) for f in still], args.acq_repeat) if still else None
        t_all = time_calls(fn, [(f["img"],) for f in frames], args.acq_repeat)
        print(acq_row(name, t_still, t_all, acc))
        if not signed and labeller == "cc" and apart:
            # With absdiff the walker's reference position is a blob too.
            nearest = []
            for f in apart:
                cands, _ = fn(f["img"])
                nearest.append(tuple(cands[int(np.argmin(np.hypot(*(cands - f["truth"]).T)))])
                               if len(cands) else None)
            print(acq_row(f"{name}, oracle choice", None, None, accuracy(nearest, apart_truths)))
    if still:
        imgs = [(f["img"],) for f in still]
        diffs = [(cv2.absdiff(f["img"], ref),) for f in still]
        bins = [(cv2.threshold(d[0], thr, 255, cv2.THRESH_BINARY)[1],) for d in diffs]
        for stage, fn, cs in (
                ("cv2.absdiff", lambda im: cv2.absdiff(im, ref), imgs),
                ("cv2.threshold (fixed)", lambda d: cv2.threshold(d, thr, 255, cv2.THRESH_BINARY), diffs),
                ("cv2.connectedComponentsWithStats", lambda bi: cv2.connectedComponentsWithStats(bi, connectivity=8),
                 bins),
                ("cv2.connectedComponentsWithStatsWithAlgorithm CCL_BBDT",
                 lambda bi: cv2.connectedComponentsWithStatsWithAlgorithm(bi, 8, cv2.CV_32S, cv2.CCL_BBDT), bins),
                ("cv2.connectedComponents (no stats)", lambda bi: cv2.connectedComponents(bi, connectivity=8), bins),
                ("cv2.findContours (external)",
                 lambda bi: cv2.findContours(bi, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE), bins)):
            print(acq_row(f"  stage: {stage}", time_calls(fn, cs, args.acq_repeat), None, None))
    if yupi and still:
        bs = yupi.BackgroundSubtraction(cv2.cvtColor(ref, cv2.COLOR_GRAY2BGR), thr)
        bgr_still = [(cv2.cvtColor(f["img"], cv2.COLOR_GRAY2BGR),) for f in still]
        acc = accuracy([bs.detect(cv2.cvtColor(f["img"], cv2.COLOR_GRAY2BGR))[1] for f in apart],
                       apart_truths) if apart else None
        print(acq_row("yupi BackgroundSubtraction (BGR; centroid of all changed pixels)",
                      time_calls(lambda fr: bs.detect(fr), bgr_still, args.acq_repeat), None, acc))

    print("\nNotes: \"timed\" = number of timed calls (frames x --repeat); the CCL_BBDT and findContours "
          "variants differ from the first row only in the labelling step; errors are Euclidean, px, against "
          "truth.csv's walker_u/v (pixel centres at integers); mean, p95 and max over the detections, the ≤ 0.5 px "
          "fraction over all scored frames (a miss counts as a failure). yupi returns integer (truncated) "
          "centroids. yupi's algorithms take BGR frames: the grey frames are converted once, outside the timing; "
          "each detect() copies the ROI and converts it to grey (or thresholds 3 channels). yupi's "
          "FrameDifferencing and OpticalFlow are not run: they need a still camera and take the centroid of "
          "everything that changed (both the old and new walker positions), like BackgroundSubtraction here.")


if __name__ == "__main__":
    main()
