#!/usr/bin/env python3
"""A Rerun recording (.rrd) of an `sms-sim view` page (issue 27, optional).

For users who have Rerun: `pip install rerun-sdk` (checked with 0.47.0; about 700 MB with its
dependencies, so never a dependency of the project). The recording carries what the page
carries, read from its JSON block: the robot's shapes in their links' frames, and every
displayed frame's link and tool poses as `sms-sim view` computed them with the controller's
forward kinematics; the tool trails, the target ghost and a second run when the page has them.

    scripts/rerun_export.py out/paper_regulation/index.html out/paper_regulation.rrd
    rerun out/paper_regulation.rrd

Entities: `<run>/<link>` (a Transform3D per frame on the timeline `t`, seconds), its shapes under
it (static), `<run>/tools/<tool>` (a point per frame) and `<run>/trails/<tool>` (static line).
Rerun keeps a translation in single precision: read back (rerun.chunk.RrdReader) the poses equal
the page's to 6e-8 m (checked on the SDRE-vs-LQR page, 2 x 501 frames); the page itself is the
exact one (1e-9 m, its tests).
"""

import argparse
import base64
import json
import re
import sys

import numpy as np
import rerun as rr

POSE = 7  # px py pz qx qy qz qw


def page_data(path):
    """The JSON block of a page written by `sms-sim view` (or `sms-hil --view`)."""
    with open(path, encoding="utf-8") as f:
        html = f.read()
    m = re.search(r'<script type="application/json" id="sms-data">(.*?)</script>', html, re.S)
    if not m:
        sys.exit(f"{path}: not an sms-sim view page (no sms-data block)")
    return json.loads(m.group(1))


def poses(track, bodies):
    """(frames, bodies, 7) array of a track's poses (little-endian f64 in base64)."""
    raw = np.frombuffer(base64.b64decode(track["poses"]), dtype="<f8")
    return raw.reshape(len(track["t"]), bodies, POSE)


def entity(name):
    """A label as one entity path part."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "run"


def log_shapes(root, scene, tint=None):
    """The shapes of the robot under `root`, each in its link's frame (static)."""
    for s in scene["shapes"]:
        body = "world" if s["body"] is None else scene["bodies"][s["body"]]
        link, name = s["name"].split("/", 1)
        path = f"{root}/{entity(body)}/{entity(link)}.{entity(name)}"
        rgba = np.array(s["rgba"])
        if tint is not None:
            rgba = 0.45 * rgba + 0.55 * np.array(tint)
        colour = (np.clip(rgba, 0, 1) * 255).astype(np.uint8)
        rr.log(path, rr.Transform3D(translation=s["p"], quaternion=rr.Quaternion(xyzw=s["q"])), static=True)
        g = s["geometry"]
        if "box" in g:
            shape = rr.Boxes3D(half_sizes=[np.array(g["box"]) / 2], colors=[colour], fill_mode="solid")
        elif "cylinder" in g:
            shape = rr.Cylinders3D(radii=[g["cylinder"][0]], lengths=[g["cylinder"][1]], colors=[colour], fill_mode="solid")
        else:
            r = g["sphere"]
            shape = rr.Ellipsoids3D(half_sizes=[[r, r, r]], colors=[colour], fill_mode="solid")
        rr.log(path, shape, static=True)


def log_track(root, scene, track, tint=None):
    """A robot's shapes and its motion on the timeline `t`."""
    nb, nt = len(scene["bodies"]), len(scene["tools"])
    p = poses(track, nb + nt)
    log_shapes(root, scene, tint)
    times = np.array(track["t"])
    for b, name in enumerate(scene["bodies"]):
        rr.send_columns(
            f"{root}/{entity(name)}",
            indexes=[rr.TimeColumn("t", duration=times)],
            columns=rr.Transform3D.columns(translation=p[:, b, :3], quaternion=p[:, b, 3:]),
        )
    for j, name in enumerate(scene["tools"]):
        xyz = p[:, nb + j, :3]
        rr.send_columns(
            f"{root}/tools/{entity(name)}",
            indexes=[rr.TimeColumn("t", duration=times)],
            columns=rr.Points3D.columns(positions=xyz).partition([1] * len(times)),
        )
        rr.log(f"{root}/trails/{entity(name)}", rr.LineStrips3D([xyz]), static=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("page", help="index.html written by sms-sim view or sms-hil --view")
    ap.add_argument("out", help="the .rrd file to write")
    a = ap.parse_args()
    data = page_data(a.page)
    scene = data.get("scene")
    if not scene or not data["tracks"]:
        sys.exit(f"{a.page}: the page has no robot to export")
    rr.init("sms-sim view", spawn=False)
    rr.save(a.out)
    rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    tints = [None, [0.91, 0.93, 0.99, 1.0], [1.0, 0.82, 0.48, 1.0]]
    for i, track in enumerate(data["tracks"]):
        log_track(entity(track["label"]), scene, track, tints[min(i, len(tints) - 1)])
    if data.get("target"):
        nb, nt = len(scene["bodies"]), len(scene["tools"])
        p = poses(data["target"], nb + nt)[0]
        log_shapes("target", scene, [0.5, 0.89, 1.0, 1.0])
        for b, name in enumerate(scene["bodies"]):
            rr.log(f"target/{entity(name)}", rr.Transform3D(translation=p[b, :3], quaternion=rr.Quaternion(xyzw=p[b, 3:])), static=True)
    print(f"wrote {a.out}: {len(data['tracks'])} run(s), {len(data['tracks'][0]['t'])} frames")


if __name__ == "__main__":
    main()
