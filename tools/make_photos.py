#!/usr/bin/env python3
"""Make data/photos/ from photographs shipped in packages (see data/README.md).

Floors: scikit-image's own sample photographs (brick, grass, gravel; CC0),
copied byte for byte from the installed wheel.

Walker sprites: photographs from Debian's tuxpaint-stamps-default (GPL-2+),
already cut out by their alpha channel. Each is turned so that the body's
long axis lies along the image's x axis, head to +x, and placed so that the
body's centre (the middle of the body's extent along and across the axis;
legs, antennae and wings left out) is exactly the image's centre
((w - 1) / 2, (h - 1) / 2). The body length in the sprite's pixels goes to
data/photos/sprites.json, which tools/footage_gen.py reads.

    apt-get download tuxpaint-stamps-default
    dpkg-deb -x tuxpaint-stamps-default_*.deb /tmp/tps
    tools/.venv/bin/python tools/make_photos.py --stamps /tmp/tps/usr/share/tuxpaint/stamps
"""

import argparse
import json
import math
import os
import shutil
import sys

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "data", "photos")

FLOORS = ["brick", "grass", "gravel"]

# name -> (stamp path, head direction hint in the original (x right, y down),
#          alpha threshold of the body, opening kernel that removes legs
#          (pixels of the original), scale)
SPRITES = {
    "fly.png": ("animals/insects/fly.png", (0.0, -1.0), 250, 11, 1.0),
    "woodlouse.png": ("animals/insects/Woodlouse.png", (-1.0, -0.4), 128, 21, 0.5),
}


def body_mask(alpha, threshold, kernel):
    mask = (alpha >= threshold).astype(np.uint8)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (kernel, kernel))
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n < 2:
        raise SystemExit("no body found")
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return (labels == biggest).astype(np.uint8)


def warp_rgba(rgba, m, size):
    """Warp with premultiplied alpha (no colour from under transparent pixels)."""
    a = rgba[:, :, 3:4].astype(np.float32) / 255.0
    pre = np.concatenate([rgba[:, :, :3].astype(np.float32) * a, a * 255.0], axis=2)
    out = cv2.warpAffine(pre, m, size, flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    out = np.clip(out, 0, 255)
    alpha = out[:, :, 3:4]
    colour = np.where(alpha > 0.5, out[:, :, :3] * 255.0 / np.maximum(alpha, 1e-3), 0)
    res = np.concatenate([np.clip(colour, 0, 255), alpha], axis=2)
    res = np.rint(res).astype(np.uint8)
    res[res[:, :, 3] == 0, :3] = 0
    return res


def make_sprite(path, head_hint, threshold, kernel, scale):
    rgba = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if rgba is None or rgba.ndim != 3 or rgba.shape[2] != 4:
        raise SystemExit(f"{path}: not an RGBA image")
    body = body_mask(rgba[:, :, 3], threshold, kernel)
    ys, xs = np.nonzero(body)
    c = np.array([xs.mean(), ys.mean()])
    cov = np.cov(np.stack([xs - c[0], ys - c[1]]))
    w, v = np.linalg.eigh(cov)
    e1 = v[:, int(np.argmax(w))]
    if e1 @ np.array(head_hint) < 0:
        e1 = -e1
    ang = math.atan2(e1[1], e1[0])
    ca, sa = math.cos(ang), math.sin(ang)
    rot = scale * np.array([[ca, sa], [-sa, ca]])  # takes e1 to +x, scaled

    # Where the whole stamp and the body land after the rotation about c.
    h0, w0 = rgba.shape[:2]
    yy, xx = np.nonzero(rgba[:, :, 3] > 0)
    pts = (rot @ np.stack([xx - c[0], yy - c[1]]))
    bpts = rot @ np.stack([xs - c[0], ys - c[1]])
    # Body centre in the rotated frame (relative to c): middle of its extents.
    bc = np.array([(bpts[0].min() + bpts[0].max()) / 2, (bpts[1].min() + bpts[1].max()) / 2])
    half = np.max(np.abs(pts - bc[:, None]), axis=1) + 3
    out_w = int(2 * math.ceil(half[0]) + 1)
    out_h = int(2 * math.ceil(half[1]) + 1)
    centre = np.array([(out_w - 1) / 2, (out_h - 1) / 2])
    # p_out = rot (p - c) - bc + centre
    t = -rot @ c - bc + centre
    m = np.hstack([rot, t[:, None]]).astype(np.float64)
    out = warp_rgba(rgba, m, (out_w, out_h))

    # Measure the body again in the result.
    body2 = body_mask(out[:, :, 3], threshold, max(3, int(round(kernel * scale)) | 1))
    ys2, xs2 = np.nonzero(body2)
    length = float(xs2.max() - xs2.min() + 1)
    width = float(ys2.max() - ys2.min() + 1)
    bcx = (xs2.max() + xs2.min()) / 2
    bcy = (ys2.max() + ys2.min()) / 2
    return out, {
        "body_length_px": length,
        "body_width_px": width,
        "body_centre_px": [float(bcx), float(bcy)],
        "image_centre_px": [float(centre[0]), float(centre[1])],
        "size_px": [out_w, out_h],
        "turned_clockwise_deg": math.degrees(-ang),
        "scale": scale,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stamps", required=True, help="tuxpaint-stamps-default's usr/share/tuxpaint/stamps")
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    import skimage

    data_dir = os.path.join(os.path.dirname(skimage.__file__), "data")
    for name in FLOORS:
        shutil.copyfile(os.path.join(data_dir, name + ".png"), os.path.join(args.out, f"floor-{name}.png"))

    meta = {}
    for name, (rel, hint, threshold, kernel, scale) in SPRITES.items():
        out, info = make_sprite(os.path.join(args.stamps, rel), hint, threshold, kernel, scale)
        cv2.imwrite(os.path.join(args.out, name), out, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        info["source"] = "tuxpaint-stamps-default 2022.06.04-1 (Debian), stamps/" + rel
        info["licence"] = "GPL-2+"
        meta[name] = info
        print(name, json.dumps(info), file=sys.stderr)
    with open(os.path.join(args.out, "sprites.json"), "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
