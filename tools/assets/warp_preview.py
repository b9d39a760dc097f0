#!/usr/bin/env python3
"""Warps landmarked frames into the texture space of assets/faces/mediapipe, to look at.

A check of the landmark JSON, not an asset step: each of the canonical mesh's triangles is mapped
from the frame's landmarks to the face's texture coordinates by its own affine map (a piecewise-affine
warp), so every frame lands on the same texture pixels and neutral/expressive pairs line up there.
Eye and mouth interiors are left black (their triangles sit on the face's copies, not on vertices 0..468).

    target/assets-venv/bin/python tools/assets/landmarks.py --frames /tmp/frames
    target/assets-venv/bin/python tools/assets/warp_preview.py --frames /tmp/frames --out /tmp/warps.png \\
        wolfgang-0 wolfgang-20 single_face-9 single_face-40
"""

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FACE = ROOT / "assets/faces/mediapipe"
N = 468


def face_uv_and_triangles(side: int):
    uv, tris = [], []
    for line in (FACE / "mesh.obj").read_text().splitlines():
        if line.startswith("vt "):
            u, v = map(float, line.split()[1:])
            uv.append((u * side, (1.0 - v) * side))
        elif line.startswith("f "):
            corners = [tuple(int(x) - 1 for x in c.split("/")) for c in line.split()[1:]]
            if all(p < N and t < N for p, t in corners):
                tris.append([p for p, _ in corners])
    return np.array(uv[:N], np.float32), tris


def warp(frame: Path, landmarks: Path, uv, tris, side: int):
    points = np.array([p[:2] for p in json.loads(landmarks.read_text())["landmarks"]], np.float32)
    image = cv2.imread(str(frame))
    out = np.zeros((side, side, 3), np.uint8)
    for t in tris:
        m = cv2.getAffineTransform(points[t], uv[t])
        warped = cv2.warpAffine(image, m, (side, side), flags=cv2.INTER_LINEAR)
        mask = np.zeros((side, side), np.uint8)
        cv2.fillConvexPoly(mask, np.int32(np.round(uv[t])), 1)
        out[mask > 0] = warped[mask > 0]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=Path, required=True, help="where landmarks.py --frames saved the PNGs")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--side", type=int, default=512)
    parser.add_argument("names", nargs="+", help="landmark file names without .json")
    args = parser.parse_args()
    uv, tris = face_uv_and_triangles(args.side)
    row = [cv2.resize(cv2.imread(str(FACE / "texture.png")), (args.side, args.side))]
    for name in args.names:
        row.append(warp(args.frames / f"{name}.png", ROOT / "tools/assets/landmarks" / f"{name}.json", uv, tris, args.side))
    cv2.imwrite(str(args.out), np.hstack(row))
    print(f"wrote {args.out}: the face's texture, then {', '.join(args.names)} in its texture space")


if __name__ == "__main__":
    main()
