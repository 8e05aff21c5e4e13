#!/usr/bin/env python3
"""Footage of a walker filmed by a following downward camera, drawn with
OpenCV and numpy, independently of walkertrack's renderer.

Writes DIR/frames/000000.jpg (or .png) ... (or, with --h264 CRF, one H.264
video DIR/video.mp4 instead), DIR/truth.csv in the layout of
shared/footage/noise-floor (t, walker_x, walker_y, cam_x, cam_y, cam_theta,
walker_u, walker_v), DIR/truth-extra.csv (per frame: the walker's heading,
speed and whether it is paused) and DIR/params.json (every parameter, the
seed, the versions).

Conventions (the same as noise-floor's):
  * ground (world) axes: x right, y up in the first frame's view; the camera
    is at (0, 0) with heading 0 in frame 0; metres;
  * cam_theta: the angle (rad, counter-clockwise) of the image's +u axis on
    the ground; the image's "up" (-v) is at cam_theta + pi/2;
  * pixel (u, v) = column, row, pixel centres at integers, the optical
    centre at ((w - 1) / 2, (h - 1) / 2):
        q = R(-cam_theta) (p - cam);  u = cu + q_x / m_per_px;  v = cv - q_y / m_per_px;
  * walker_x, walker_y: the body's centre (the sprite's body_centre_px in
    data/photos/sprites.json, or the ellipse's centre), exact: the image is
    drawn from the same numbers; t = frame / fps.

Model: a large floor (a photograph, mirror-tiled, its tones normalised), a
walker moving as a correlated random walk with stop-and-go pauses, drawn as
a photographed insect (sprite, turned to its heading, scaled to a body
length in mm) or a dark (or bright) ellipse; a camera that re-centres on it
stop and go, or follows it smoothly, optionally turning as it travels.
Everything is drawn at SS x the resolution (floor bilinear, sprite warped
with premultiplied alpha) and area-averaged down, so sub-pixel positions
are exact. Then, in this order: uneven light fixed to the ground, a soft
shadow edge sweeping back and forth across the view, vignetting, defocus
blur, gain drift, sensor noise (read and shot), 8-bit quantisation, JPEG;
or, with --h264 CRF, the 8-bit frames piped to the ffmpeg program and
encoded as a camera or phone would (libx264 at that CRF and --h264-preset,
its B-frames and look-ahead, yuv420p, constant frame rate, MP4): no
uncompressed frame is kept.

    tools/.venv/bin/python tools/footage_gen.py --preset brick-ant-jpeg --seed 1 --out DIR
    tools/.venv/bin/python tools/footage_gen.py --list-presets
"""

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PHOTOS = os.path.join(ROOT, "data", "photos")

DEFAULTS = dict(
    frames=900,
    fps=30.0,
    width=512,
    height=512,
    m_per_px=0.000634,
    ss=4,
    floor=os.path.join(PHOTOS, "floor-brick.png"),
    floor_m_per_px=None,  # default: the camera's m_per_px
    floor_mean=150.0,
    floor_std=30.0,
    walker="sprite:" + os.path.join(PHOTOS, "fly.png"),
    walker_length_mm=12.0,
    walker_width_ratio=0.4,  # ellipse only: width / length
    walker_mean=55.0,  # mean grey of the walker's body before light and gain
    walker_contrast=None,  # if set: walker_mean = the floor's median grey + this (e.g. -15)
    walker_texture=1.0,  # sprite texture gain around that mean (0: flat silhouette)
    wing_alpha=1.0,  # sprite: factor on the opacity of its translucent parts (the fly's wings)
    speed_mm_s=20.0,
    speed_spread=0.25,  # log-normal spread of each bout's speed
    turn_diffusion=0.8,  # rad^2/s of the heading's random walk
    bout_turn_rate=0.35,  # rad/s: spread of each bout's steady turning
    walk_bout_s=4.0,  # mean walking bout
    pause_s=1.2,  # mean pause (0: never pauses)
    accel_mm_s2=150.0,
    camera="stopgo",  # stopgo | smooth | fixed
    # a recorded robot-and-ant track (yupi's tracking JSON, data/README.md):
    # walker and camera replay it (its frame rate; --frames at most its length)
    track="",
    track_pixels_per_m=6300.0,
    trigger_frac=0.35,  # stopgo: starts when the walker is this far from the centre (fraction of the half-height)
    settle_frac=0.04,  # stopgo: stops when it is this close
    cam_speed_mm_s=60.0,
    cam_accel_mm_s2=300.0,
    smooth_tau_s=0.6,  # smooth: time constant of the following
    cam_rotate="none",  # none | travel (turns its image-up to the direction of travel) | wobble (slow turns now and then)
    cam_rot_max_dps=30.0,
    jpeg=90,  # quality; 0 writes PNG
    h264=0,  # CRF: the frames one H.264 video.mp4 (ffmpeg, libx264, yuv420p) instead of images; 0: images
    h264_preset="medium",  # x264's preset for --h264
    vignette=1.0,  # brightness in the image's corners relative to its centre (1: none)
    light=0.0,  # amplitude of the uneven light fixed to the ground (0.2: +-20 %)
    light_wavelength_mm=120.0,
    shadow=0.0,  # depth of a soft shadow edge sweeping across the view (0.4: 40 % darker)
    shadow_width_mm=25.0,
    shadow_period_s=20.0,
    gain_drift=0.0,  # +- fraction over the run
    noise=1.0,  # read noise, grey levels (sigma)
    shot=0.0,  # shot noise: variance = shot * level
    blur=0.0,  # defocus, Gaussian sigma in output pixels
)

# What several footage classes share: the fly's picture, the brick floor at
# its scale, brick-ant-jpeg's whole scene.
FLY = "sprite:" + os.path.join(PHOTOS, "fly.png")
BRICK = dict(floor=os.path.join(PHOTOS, "floor-brick.png"), floor_m_per_px=0.00127)
GRAVEL = os.path.join(PHOTOS, "floor-gravel.png")
BRICK_ANT = dict(
    BRICK, walker=FLY, walker_length_mm=12.0, jpeg=75, camera="stopgo", noise=1.5, light=0.08, blur=0.4
)

PRESETS = {
    "brick-ant-jpeg": BRICK_ANT,
    # brick-ant-jpeg's scene (made with its seed, the same frames before
    # compression) filmed as a video: H.264 at CRF 23, ffmpeg's default.
    "brick-h264": dict(BRICK_ANT, jpeg=0, h264=23),
    "grass-ir": dict(
        floor=os.path.join(PHOTOS, "floor-grass.png"),
        floor_mean=85.0,
        floor_std=28.0,
        walker=FLY,
        walker_length_mm=12.0,
        walker_mean=215.0,
        walker_texture=0.35,
        wing_alpha=0.3,  # the wings' membranes let the dark floor through
        jpeg=85,
        camera="stopgo",
        noise=2.0,
        blur=0.5,
    ),
    "vignette-drift": dict(
        floor=GRAVEL,
        walker="ellipse",
        walker_length_mm=10.0,
        walker_mean=50.0,
        jpeg=90,
        camera="stopgo",
        vignette=0.4,
        light=0.15,
        shadow=0.45,
        gain_drift=0.2,
        noise=3.0,
        shot=0.5,
        blur=0.5,
    ),
    "low-contrast": dict(
        floor=GRAVEL,
        floor_m_per_px=0.00095,
        floor_mean=140.0,
        floor_std=12.0,
        walker=FLY,
        walker_length_mm=12.0,
        walker_contrast=-15.0,  # 15 grey levels under the floor's median
        walker_texture=0.2,
        jpeg=90,
        camera="stopgo",
        noise=2.0,
        blur=1.0,
    ),
    "hires": dict(
        width=1280,
        height=720,
        m_per_px=0.000160,
        floor=GRAVEL,
        floor_m_per_px=0.000320,
        walker=FLY,
        walker_length_mm=12.0,  # 75 px at 0.16 mm/px
        jpeg=90,
        camera="smooth",
        noise=1.5,
        blur=0.8,
        ss=3,
    ),
    "rotating": dict(
        BRICK,
        walker=FLY,
        walker_length_mm=12.0,
        jpeg=85,
        camera="smooth",
        cam_rotate="travel",
        cam_rot_max_dps=30.0,
        noise=1.5,
        blur=0.4,
    ),
    "woodlouse-gravel": dict(
        floor=GRAVEL,
        walker="sprite:" + os.path.join(PHOTOS, "woodlouse.png"),
        walker_length_mm=10.0,
        walker_mean=45.0,
        speed_mm_s=29.0,
        jpeg=85,
        camera="stopgo",
        cam_rotate="wobble",
        cam_rot_max_dps=8.0,
        light=0.1,
        noise=1.5,
        blur=0.5,
    ),
    # the camera and the walker of a real run (data/robot-ant-track.json, the
    # earlier instrument's: 59.94 fps, the robot following an ant for 73 s,
    # turning 134 degrees) over a brick photograph, the fly sprite as the ant
    "robot-track": dict(
        BRICK_ANT,
        track=os.path.join(ROOT, "data", "robot-ant-track.json"),
        frames=4371,
        jpeg=85,
    ),
}


# ----------------------------------------------------------------------------
# Motion


def rot(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def simulate(p, rng):
    """Walker and camera at every frame time (substeps in between)."""
    fps, n = p["fps"], p["frames"]
    sub = 10
    dt = 1.0 / (fps * sub)
    half_h = 0.5 * min(p["width"], p["height"]) * p["m_per_px"]
    v0 = p["speed_mm_s"] / 1000
    acc = p["accel_mm_s2"] / 1000
    cam_vmax = p["cam_speed_mm_s"] / 1000
    cam_acc = p["cam_accel_mm_s2"] / 1000
    rot_max = math.radians(p["cam_rot_max_dps"])

    # walker: starts within half a pixel of frame 0's centre, walking
    w = rng.uniform(-0.5, 0.5, 2) * p["m_per_px"]
    heading = rng.uniform(-math.pi, math.pi)
    speed = 0.0
    walking = True
    bout_left = rng.exponential(p["walk_bout_s"])
    bout_speed = v0 * math.exp(p["speed_spread"] * rng.standard_normal())
    bout_turn = p["bout_turn_rate"] * rng.standard_normal()

    cam = np.zeros(2)
    cam_v = np.zeros(2)
    theta = 0.0
    moving = False
    wobble_target = 0.0
    wobble_left = rng.exponential(6.0)

    rows = []
    for k in range(n):
        rows.append((k / fps, w[0], w[1], cam[0], cam[1], theta, heading, speed, 0 if walking else 1))
        for _ in range(sub):
            # --- walker: stop and go
            bout_left -= dt
            if bout_left <= 0:
                if walking and p["pause_s"] > 0:
                    walking = False
                    bout_left = max(0.3, rng.exponential(p["pause_s"]))
                else:
                    walking = True
                    bout_left = rng.exponential(p["walk_bout_s"])
                    bout_speed = v0 * math.exp(p["speed_spread"] * rng.standard_normal())
                    bout_turn = p["bout_turn_rate"] * rng.standard_normal()
            target = bout_speed if walking else 0.0
            speed += float(np.clip(target - speed, -acc * dt, acc * dt))
            if speed > 1e-6:
                heading = wrap(
                    heading + bout_turn * dt + math.sqrt(p["turn_diffusion"] * dt) * rng.standard_normal()
                )
                w = w + speed * dt * np.array([math.cos(heading), math.sin(heading)])

            # --- camera
            d = w - cam
            dist = float(np.hypot(*d))
            if p["camera"] == "fixed":
                v_des = np.zeros(2)
            elif p["camera"] == "stopgo":
                if not moving and dist > p["trigger_frac"] * half_h:
                    moving = True
                if moving and dist < p["settle_frac"] * half_h and float(np.hypot(*cam_v)) < 0.2 * cam_vmax:
                    moving = False
                if moving:
                    # slow down in time to stop on the walker
                    vs = min(cam_vmax, math.sqrt(2 * cam_acc * 0.7 * dist))
                    v_des = d / max(dist, 1e-9) * vs
                else:
                    v_des = np.zeros(2)
            else:  # smooth
                v_des = d / p["smooth_tau_s"]
                vn = float(np.hypot(*v_des))
                if vn > cam_vmax:
                    v_des *= cam_vmax / vn
            dv = v_des - cam_v
            dvn = float(np.hypot(*dv))
            if dvn > cam_acc * dt:
                dv *= cam_acc * dt / dvn
            cam_v = cam_v + dv
            cam = cam + cam_v * dt

            if p["cam_rotate"] == "travel":
                vn = float(np.hypot(*cam_v))
                if vn > 0.15 * cam_vmax:
                    want = math.atan2(cam_v[1], cam_v[0]) - math.pi / 2
                    theta += float(np.clip(wrap(want - theta), -rot_max * dt, rot_max * dt))
            elif p["cam_rotate"] == "wobble":
                wobble_left -= dt
                if wobble_left <= 0:
                    wobble_target = rng.uniform(-0.35, 0.35)
                    wobble_left = rng.exponential(6.0)
                theta += float(np.clip(wrap(wobble_target - theta), -rot_max * dt, rot_max * dt))
    return np.array(rows)


def replay_track(p):
    """Walker and camera at every frame time from a recorded track: yupi's
    tracking JSON (`r_ac`, the ant's pixel in each frame; `affine_params`,
    the ground's similarity motion between frames; data/README.md gives the
    convention), rebuilt on the ground as yupi does, then moved so that
    frame 0's camera is at (0, 0) with heading 0. The walker's whole-pixel
    positions are smoothed (Gaussian, sigma 3 frames) so that the truth is
    a walker's path, not its quantisation; its heading is its direction of
    travel over 0.2 s, kept while it stands still (under 2 mm/s)."""
    with open(p["track"]) as f:
        track = json.load(f)
    ppm = p["track_pixels_per_m"]
    n = min(int(p["frames"]), len(track["r_ac"]))
    p["frames"] = n
    p["fps"] = float(track["fps"])
    fps = p["fps"]
    px = np.array(track["r_ac"][:n], dtype=np.float64)
    aff = np.array(track["affine_params"][:n], dtype=np.float64)
    # the original frames were 1920 x 1080: their centre is the camera's
    centre = np.array([959.5 / ppm, -539.5 / ppm])
    theta_c = np.cumsum(-aff[:, 0])
    cam = np.zeros((n, 2))
    walker = np.zeros((n, 2))
    c = np.zeros(2)
    for k in range(n):
        rt = rot(theta_c[k]).T
        if k > 0:
            c = c + rt @ -np.array([aff[k, 1] / ppm, -aff[k, 2] / ppm])
        walker[k] = rt @ np.array([px[k, 0] / ppm, -px[k, 1] / ppm]) + c
        cam[k] = rt @ centre + c
    # smooth the walker's whole pixels: a Gaussian of 3 frames
    kern = np.exp(-0.5 * (np.arange(-9, 10) / 3.0) ** 2)
    kern /= kern.sum()
    padded = np.pad(walker, ((9, 9), (0, 0)), mode="edge")
    walker = np.stack([np.convolve(padded[:, i], kern, mode="valid") for i in range(2)], axis=1)
    # the image's +u axis on the ground: R(theta_c)^T (1, 0)
    phi = -theta_c
    r0 = rot(-phi[0])
    walker = (r0 @ (walker - cam[0]).T).T
    cam_rel = (r0 @ (cam - cam[0]).T).T
    phi = np.array([wrap(a - phi[0]) for a in phi])
    lag = max(1, int(round(0.1 * fps)))
    heading, rows = 0.0, []
    for k in range(n):
        a, b = walker[max(0, k - lag)], walker[min(n - 1, k + lag)]
        speed = float(np.hypot(*(b - a))) / ((min(n - 1, k + lag) - max(0, k - lag)) / fps)
        if speed > 0.002:
            heading = math.atan2(b[1] - a[1], b[0] - a[0])
        rows.append((k / fps, walker[k, 0], walker[k, 1], cam_rel[k, 0], cam_rel[k, 1], phi[k], heading, speed,
                     0 if speed > 0.002 else 1))
    # before the first motion, the first heading it walks in
    first = next((i for i, r in enumerate(rows) if r[8] == 0), 0)
    rows = [r[:6] + (rows[first][6],) + r[7:] if i < first else r for i, r in enumerate(rows)]
    return np.array(rows)


def project(p, wx, wy, cx, cy, th):
    """Ground point -> pixel (u, v), pixel centres at integers."""
    cu, cv_ = (p["width"] - 1) / 2, (p["height"] - 1) / 2
    dx, dy = wx - cx, wy - cy
    c, s = math.cos(th), math.sin(th)
    qx = c * dx + s * dy
    qy = -s * dx + c * dy
    return cu + qx / p["m_per_px"], cv_ - qy / p["m_per_px"]


# ----------------------------------------------------------------------------
# Appearance


def load_floor(p):
    img = cv2.imread(p["floor"], cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise SystemExit(f"cannot read floor {p['floor']}")
    f = img.astype(np.float32)
    f = (f - f.mean()) / max(f.std(), 1e-6) * p["floor_std"] + p["floor_mean"]
    return f


def load_walker(p, rng):
    """(premultiplied tone, alpha, anchor (x, y), sprite px per output px at 1x, info)."""
    body_px_out = p["walker_length_mm"] / 1000 / p["m_per_px"]
    if p["walker"] == "ellipse":
        length = 240.0
        width = length * p["walker_width_ratio"]
        size = (int(length + 16) | 1, int(width + 16) | 1)
        xs = np.arange(size[0]) - (size[0] - 1) / 2
        ys = np.arange(size[1]) - (size[1] - 1) / 2
        X, Y = np.meshgrid(xs, ys)
        r = np.sqrt((X / (length / 2)) ** 2 + (Y / (width / 2)) ** 2)
        alpha = np.clip((1 - r) * (width / 2) + 0.5, 0, 1).astype(np.float32)
        tone = np.full_like(alpha, p["walker_mean"])
        anchor = ((size[0] - 1) / 2, (size[1] - 1) / 2)
        info = {"kind": "ellipse", "body_length_px": length}
        body_len = length
    else:
        path = p["walker"].split(":", 1)[1]
        rgba = cv2.imread(path, cv2.IMREAD_UNCHANGED)
        if rgba is None or rgba.shape[2] != 4:
            raise SystemExit(f"cannot read RGBA sprite {path}")
        meta_path = os.path.join(os.path.dirname(path), "sprites.json")
        with open(meta_path) as f:
            meta = json.load(f)[os.path.basename(path)]
        alpha = rgba[:, :, 3].astype(np.float32) / 255
        grey = cv2.cvtColor(rgba[:, :, :3], cv2.COLOR_BGR2GRAY).astype(np.float32)
        body = alpha > 0.98
        if p["wing_alpha"] != 1.0:
            # translucent membranes (alpha about 0.75 in the fly) let more floor through
            alpha = np.where((alpha > 0.3) & (alpha < 0.98), alpha * p["wing_alpha"], alpha).astype(np.float32)
        m = float((grey * body).sum() / max(body.sum(), 1))
        tone = p["walker_mean"] + p["walker_texture"] * (grey - m)
        tone = np.clip(tone, 0, 255).astype(np.float32)
        anchor = tuple(meta["body_centre_px"])
        body_len = meta["body_length_px"]
        info = {"kind": "sprite", "file": os.path.relpath(path, ROOT), **meta}
    scale = body_px_out / body_len  # output px per sprite px
    # How far the darkness-weighted centroid sits from the body's centre, along
    # the body's axis (+: towards the head): what a blob detector is biased by.
    dark = alpha * np.clip(p["floor_mean"] - tone, 0, None) if p["walker_mean"] < p["floor_mean"] else alpha * np.clip(tone - p["floor_mean"], 0, None)
    ys, xs = np.mgrid[0 : alpha.shape[0], 0 : alpha.shape[1]]
    sw = float(dark.sum())
    info["blob_centroid_offset_mm"] = [
        float(((xs * dark).sum() / sw - anchor[0]) * scale * p["m_per_px"] * 1000),
        float(-((ys * dark).sum() / sw - anchor[1]) * scale * p["m_per_px"] * 1000),
    ]
    info["body_length_out_px"] = body_px_out
    return tone * alpha, alpha, anchor, scale, info


class Walker:
    """The sprite pre-shrunk (area) to about SS x its final size, then warped per frame."""

    def __init__(self, pre, alpha, anchor, scale, ss):
        f = scale * ss
        h, w = alpha.shape
        dw, dh = max(2, round(w * f)), max(2, round(h * f))
        if f < 1:
            stack = np.dstack([pre, alpha])
            small = cv2.resize(stack, (dw, dh), interpolation=cv2.INTER_AREA)
            fx, fy = dw / w, dh / h
        else:
            small = np.dstack([pre, alpha])
            fx = fy = 1.0
        self.pre = np.ascontiguousarray(small[:, :, 0])
        self.alpha = np.ascontiguousarray(small[:, :, 1])
        # anchor in the shrunk sprite (pixel centres at integers)
        self.anchor = np.array([(anchor[0] + 0.5) * fx - 0.5, (anchor[1] + 0.5) * fy - 0.5])
        self.rest = np.array([f / fx, f / fy])  # the remaining scale, applied by the warp
        self.radius = 0.5 * math.hypot(self.pre.shape[1] * self.rest[0], self.pre.shape[0] * self.rest[1]) + 3

    def draw(self, canvas, x, y, angle):
        """Composite onto canvas (SS pixels) with the anchor at (x, y), the
        sprite's +x turned by `angle` (image coordinates, y down)."""
        H, W = canvas.shape
        r = self.radius
        x0, y0 = int(math.floor(x - r)), int(math.floor(y - r))
        x1, y1 = int(math.ceil(x + r)), int(math.ceil(y + r))
        cx0, cy0, cx1, cy1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
        if cx1 <= cx0 or cy1 <= cy0:
            return
        c, s = math.cos(angle), math.sin(angle)
        A = np.array([[c, -s], [s, c]]) @ np.diag(self.rest)
        t = np.array([x - cx0, y - cy0]) - A @ self.anchor
        M = np.hstack([A, t[:, None]])
        size = (cx1 - cx0, cy1 - cy0)
        a = cv2.warpAffine(self.alpha, M, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        pre = cv2.warpAffine(self.pre, M, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        roi = canvas[cy0:cy1, cx0:cx1]
        roi *= 1 - a
        roi += pre


def light_field(rng, p):
    """A smooth random field on the ground, mean 0, about +-1."""
    k = 6
    lam = p["light_wavelength_mm"] / 1000
    waves = []
    for _ in range(k):
        wl = lam * math.exp(rng.uniform(-0.5, 0.5))
        a = rng.uniform(0, 2 * math.pi)
        waves.append((2 * math.pi / wl * math.cos(a), 2 * math.pi / wl * math.sin(a), rng.uniform(0, 2 * math.pi)))
    return waves, math.sqrt(2.0 / k)


# ----------------------------------------------------------------------------


def render(p, out_dir):
    seed = p["seed"]
    rng = np.random.default_rng(seed)
    cv2.setNumThreads(1)
    W, H, ss = p["width"], p["height"], p["ss"]
    mpp = p["m_per_px"]
    tmpp = p["floor_m_per_px"] or mpp

    traj = replay_track(p) if p["track"] else simulate(p, rng)
    floor = load_floor(p)
    if p["walker_contrast"] is not None:
        p["walker_mean"] = float(np.median(floor)) + p["walker_contrast"]
    pre, alpha, anchor, scale, winfo = load_walker(p, rng)
    walker = Walker(pre, alpha, anchor, scale, ss)
    fh, fw = floor.shape
    floor_origin = rng.uniform(0, 1, 2) * np.array([2 * fw, 2 * fh]) * tmpp  # where ground (0,0) falls in the tiling
    waves, wnorm = light_field(rng, p)
    shadow_dir = rng.uniform(0, 2 * math.pi)
    shadow_n = np.array([math.cos(shadow_dir), math.sin(shadow_dir)])
    gain_phase = rng.uniform(0, 2 * math.pi)

    cu, cv_ = (W - 1) / 2, (H - 1) / 2
    # output pixel grid -> camera-plane metres (for the light fields)
    uu, vv = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    qx = (uu - cu) * mpp
    qy = -(vv - cv_) * mpp
    if p["vignette"] < 1:
        r2 = ((uu - cu) ** 2 + (vv - cv_) ** 2) / (cu**2 + cv_**2)
        kv = 1 / math.sqrt(p["vignette"]) - 1
        vig = (1 / (1 + kv * r2) ** 2).astype(np.float32)
    else:
        vig = None

    video = H264Writer(os.path.join(out_dir, "video.mp4"), p) if p["h264"] > 0 else None
    frames_dir = os.path.join(out_dir, "frames")
    if video is None:
        os.makedirs(frames_dir, exist_ok=True)
    ext = "jpg" if p["jpeg"] > 0 else "png"
    duration = p["frames"] / p["fps"]
    truth = []
    t0 = time.time()
    for k, (t, wx, wy, cx, cy, th, heading, speed, paused) in enumerate(traj):
        # --- floor at SS x: SS pixel (j, i) -> output (u, v) -> ground -> texel
        c, s = math.cos(th), math.sin(th)
        # output u = (j + 0.5) / ss - 0.5
        S = np.array([[1 / ss, 0, 0.5 / ss - 0.5], [0, 1 / ss, 0.5 / ss - 0.5], [0, 0, 1]])
        C = np.array([[mpp, 0, -cu * mpp], [0, -mpp, cv_ * mpp], [0, 0, 1]])  # (u, v) -> camera metres
        R = np.array([[c, -s, cx], [s, c, cy], [0, 0, 1]])  # camera -> ground
        T = np.array([[1 / tmpp, 0, floor_origin[0] / tmpp], [0, -1 / tmpp, floor_origin[1] / tmpp], [0, 0, 1]])
        M = (T @ R @ C @ S)[:2]
        M[0, 2] %= 2 * fw
        M[1, 2] %= 2 * fh
        canvas = cv2.warpAffine(
            floor, M, (W * ss, H * ss), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REFLECT
        )
        # --- walker
        u, v = project(p, wx, wy, cx, cy, th)
        angle = -(heading - th)  # image angle (y down) of the heading
        walker.draw(canvas, ss * (u + 0.5) - 0.5, ss * (v + 0.5) - 0.5, angle)
        img = cv2.resize(canvas, (W, H), interpolation=cv2.INTER_AREA)

        # --- light on the ground
        if p["light"] > 0 or p["shadow"] > 0:
            gx = cx + c * qx - s * qy
            gy = cy + s * qx + c * qy
            L = np.ones((H, W))
            if p["light"] > 0:
                f = np.zeros((H, W))
                for kx, ky, ph in waves:
                    f += np.cos(kx * gx + ky * gy + ph)
                L *= 1 + p["light"] * np.clip(f * wnorm, -1.5, 1.5) / 1.5
            if p["shadow"] > 0:
                # a soft shadow edge (the robot's, a person's) that sweeps back
                # and forth across the view, so over the ground as well
                amp = 0.7 * min(cu, cv_) * mpp
                d = shadow_n[0] * qx + shadow_n[1] * qy - amp * math.sin(2 * math.pi * t / p["shadow_period_s"])
                L *= 1 - p["shadow"] / (1 + np.exp(-d / (p["shadow_width_mm"] / 1000)))
            img = img * L.astype(np.float32)
        if vig is not None:
            img = img * vig
        if p["blur"] > 0:
            img = cv2.GaussianBlur(img, (0, 0), p["blur"])
        if p["gain_drift"] > 0:
            img = img * (1 + p["gain_drift"] * math.sin(2 * math.pi * t / duration + gain_phase))
        if p["shot"] > 0 or p["noise"] > 0:
            var = p["noise"] ** 2 + p["shot"] * np.clip(img, 0, None)
            img = img + np.sqrt(var) * rng.standard_normal(img.shape).astype(np.float32)
        out = np.clip(np.rint(img), 0, 255).astype(np.uint8)
        if video is not None:
            video.write(out)
        else:
            name = os.path.join(frames_dir, f"{k:06d}.{ext}")
            if ext == "jpg":
                ok = cv2.imwrite(name, out, [cv2.IMWRITE_JPEG_QUALITY, int(p["jpeg"])])
            else:
                ok = cv2.imwrite(name, out)
            if not ok:
                raise SystemExit(f"cannot write {name}")
        truth.append((t, wx, wy, cx, cy, th, u, v))
        if k % 100 == 0:
            print(f"frame {k}/{p['frames']}  {time.time() - t0:.1f} s", file=sys.stderr)

    if video is not None:
        video.close()
    np.savetxt(
        os.path.join(out_dir, "truth.csv"),
        np.array(truth),
        delimiter=",",
        header="t,walker_x,walker_y,cam_x,cam_y,cam_theta,walker_u,walker_v",
        comments="",
    )
    with open(os.path.join(out_dir, "truth-extra.csv"), "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["frame", "t", "walker_heading", "walker_speed", "paused"])
        for k, row in enumerate(traj):
            wr.writerow([k, f"{row[0]:.9f}", f"{row[6]:.9f}", f"{row[7]:.9f}", int(row[8])])

    u = np.array([r[6] for r in truth])
    v = np.array([r[7] for r in truth])
    step = np.hypot(np.diff(traj[:, 1]), np.diff(traj[:, 2]))
    cam_step = np.hypot(np.diff(traj[:, 3]), np.diff(traj[:, 4]))
    summary = {
        "walker_path_m": float(step.sum()),
        "walker_net_m": float(math.hypot(traj[-1, 1] - traj[0, 1], traj[-1, 2] - traj[0, 2])),
        "camera_path_m": float(cam_step.sum()),
        "camera_turn_max_dps": float(np.degrees(np.abs(np.diff(traj[:, 5]))).max() * p["fps"]) if len(traj) > 1 else 0.0,
        "paused_fraction": float(traj[:, 8].mean()),
        "walker_max_offset_px": float(np.hypot(u - (W - 1) / 2, v - (H - 1) / 2).max()),
        "walker_in_view_fraction": float(((u >= 0) & (u <= W - 1) & (v >= 0) & (v <= H - 1)).mean()),
    }
    params = dict(p)
    params["walker_info"] = winfo
    params["summary"] = summary
    params["versions"] = {"python": sys.version.split()[0], "numpy": np.__version__, "opencv": cv2.__version__}
    if video is not None:
        params["versions"]["ffmpeg"] = video.version
        params["h264_command"] = " ".join(video.command)
    for key in ("floor", "walker"):
        params[key] = params[key].replace(ROOT + os.sep, "")
    with open(os.path.join(out_dir, "params.json"), "w") as f:
        json.dump(params, f, indent=2)
        f.write("\n")
    print(json.dumps(summary), f"({time.time() - t0:.1f} s)", file=sys.stderr)


class H264Writer:
    """The frames, in order, piped as raw grey to the ffmpeg program, which
    encodes them into one H.264 MP4 (libx264 at CRF p["h264"] and preset
    p["h264_preset"], one thread, yuv420p, constant frame rate p["fps"])."""

    def __init__(self, path, p):
        try:
            banner = subprocess.run(["ffmpeg", "-version"], capture_output=True, text=True, check=True).stdout
        except (OSError, subprocess.CalledProcessError) as e:
            raise SystemExit(f"--h264 needs the ffmpeg program: {e}")
        self.version = banner.split("\n")[0].replace("ffmpeg version ", "").split(" ")[0]
        self.path = path
        self.command = [
            "ffmpeg", "-hide_banner", "-nostdin", "-v", "error", "-y",
            "-f", "rawvideo", "-pix_fmt", "gray", "-video_size", f"{p['width']}x{p['height']}",
            "-framerate", repr(float(p["fps"])), "-i", "pipe:0",
            # One thread: x264's output depends on its thread count, and the
            # same command must give the same bytes on any machine.
            "-c:v", "libx264", "-preset", p["h264_preset"], "-crf", str(p["h264"]), "-threads", "1",
            "-pix_fmt", "yuv420p", "-fps_mode", "cfr", "-movflags", "+faststart", path,
        ]
        self.child = subprocess.Popen(self.command, stdin=subprocess.PIPE)

    def write(self, frame):
        try:
            self.child.stdin.write(np.ascontiguousarray(frame).tobytes())
        except BrokenPipeError:
            raise SystemExit(f"ffmpeg stopped while writing {self.path} (exit status {self.child.wait()})")

    def close(self):
        self.child.stdin.close()
        if self.child.wait() != 0:
            raise SystemExit(f"ffmpeg failed writing {self.path} (exit status {self.child.returncode})")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", help="output folder (frames/, truth.csv, truth-extra.csv, params.json)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--preset", choices=sorted(PRESETS), help="a footage class; other options override it")
    ap.add_argument("--list-presets", action="store_true")
    for key, val in DEFAULTS.items():
        flag = "--" + key.replace("_", "-")
        if val is None:
            ap.add_argument(flag, type=float, default=None)
        else:
            ap.add_argument(flag, type=type(val), default=None)
    args = ap.parse_args()
    if args.list_presets:
        for name, pr in PRESETS.items():
            print(name, json.dumps({k: (v.replace(ROOT + os.sep, "") if isinstance(v, str) else v) for k, v in pr.items()}))
        return
    if not args.out:
        ap.error("--out is required")
    p = dict(DEFAULTS)
    if args.preset:
        p.update(PRESETS[args.preset])
    for key in DEFAULTS:
        val = getattr(args, key)
        if val is not None:
            p[key] = val
    p["seed"] = args.seed
    p["preset"] = args.preset
    if p["camera"] not in ("stopgo", "smooth", "fixed"):
        ap.error("--camera: stopgo, smooth or fixed")
    if p["cam_rotate"] not in ("none", "travel", "wobble"):
        ap.error("--cam-rotate: none, travel or wobble")
    if not (p["walker"] == "ellipse" or p["walker"].startswith("sprite:")):
        ap.error("--walker: ellipse or sprite:PATH")
    if not 0 <= p["h264"] <= 51:
        ap.error("--h264: a CRF from 1 to 51 (0: images, not a video)")
    if p["h264"] > 0 and p["jpeg"] > 0:
        ap.error("--h264 with --jpeg: a camera compresses once; give --jpeg 0")
    os.makedirs(args.out, exist_ok=True)
    render(p, args.out)


if __name__ == "__main__":
    main()
