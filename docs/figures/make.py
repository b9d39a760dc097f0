#!/usr/bin/env python3
"""Re-makes the README's figures: `python3 docs/figures/make.py` from the repository root, after
`cargo build --release`. Each figure is `facecast render --compare` (without PERIs on the left, with
them on the right) of a .fap file here, frames stacked top to bottom; `smile-turn.png` compares
front-only PERIs (the face with its side views taken out) with the front + side blend instead. The
zoomed rows are 2x crops of the same renders. `livelink-take.png` is frames of the real Live Link
Face takes in `../shared/samples/arkit/` (converted by `facecast fap convert`), side by side. Needs
Pillow (only to stack and crop the renders)."""

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
FACECAST = ROOT / "target" / "release" / "facecast"
SIZE = 320


def render(fap: str, out: Path, *extra: str) -> list[Image.Image]:
    subprocess.run([str(FACECAST), "render", str(HERE / fap), "--out", str(out), "--size", str(SIZE), *extra],
                   check=True, stdout=subprocess.DEVNULL)
    return [Image.open(p).convert("RGB") for p in sorted(out.glob("frame_*.png"))]


def zoom(image: Image.Image, box: tuple[float, float, float, float]) -> Image.Image:
    """A 2x crop of `box` (in shares of one panel's size) from each half of a compare image, side by
    side."""
    x0, y0, x1, y1 = (round(v * SIZE) for v in box)
    halves = [image.crop((x0 + dx, y0, x1 + dx, y1)).resize(((x1 - x0) * 2, (y1 - y0) * 2), Image.LANCZOS)
              for dx in (0, image.width // 2)]
    out = Image.new("RGB", (halves[0].width * 2, halves[0].height))
    out.paste(halves[0], (0, 0))
    out.paste(halves[1], (halves[0].width, 0))
    return out


def stack(rows: list[Image.Image], path: Path) -> None:
    width = max(r.width for r in rows)
    sheet = Image.new("RGB", (width, sum(r.height for r in rows)), (36, 40, 52))
    y = 0
    for r in rows:
        sheet.paste(r, ((width - r.width) // 2, y))
        y += r.height
    # 256 colours, dithered: a third of the bytes, and no visible change at this size.
    sheet.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.FLOYDSTEINBERG).save(path, optimize=True)


def side_by_side(a: Image.Image, b: Image.Image) -> Image.Image:
    out = Image.new("RGB", (a.width + b.width, max(a.height, b.height)))
    out.paste(a, (0, 0))
    out.paste(b, (a.width, 0))
    return out


TAKES = ROOT.parent / "shared" / "samples" / "arkit"
# (take, frame, what it shows): a smile, talking, a blink, the widest jaw, a funnel.
TAKE_FRAMES = [
    ("S07-001", 420, "smile"),
    ("S07-001", 441, "talking"),
    ("S07-001", 1130, "blink"),
    ("apfel", 890, "jaw open"),
    ("apfel", 1465, "funnel"),
]


def live_link_take(tmp: Path) -> None:
    if not TAKES.is_dir():
        print(f"{TAKES} is absent: livelink-take.png is not re-made")
        return
    panels = []
    for take, frame, _ in TAKE_FRAMES:
        fap = tmp / f"{take}.fap"
        if not fap.exists():
            subprocess.run([str(FACECAST), "fap", "convert", str(TAKES / f"{take}.csv"), str(fap)], check=True,
                           stdout=subprocess.DEVNULL)
        out = tmp / f"{take}-{frame}.png"
        subprocess.run([str(FACECAST), "render", str(fap), "--frame", str(frame), "--size", str(SIZE), "--out",
                        str(out)], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        panels.append(Image.open(out).convert("RGB"))
    row = panels[0]
    for p in panels[1:]:
        row = side_by_side(row, p)
    stack([row], HERE / "livelink-take.png")


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    try:
        surprise = render("surprise.fap", tmp / "surprise", "--compare")
        stack(surprise + [zoom(surprise[-1], (0.25, 0.04, 0.75, 0.30))], HERE / "surprise.png")
        smile = render("smile.fap", tmp / "smile", "--compare")
        stack(smile + [zoom(smile[-1], (0.18, 0.28, 0.82, 0.70))], HERE / "smile.png")
        blend = render("anxiety-surprise.fap", tmp / "blend", "--compare")
        stack(blend + [zoom(blend[1], (0.25, 0.04, 0.75, 0.30))], HERE / "anxiety-surprise.png")
        # Front only: the embedded face's folder with its side views taken out.
        front_only = tmp / "front-only"
        shutil.copytree(ROOT / "assets" / "faces" / "james", front_only)
        manifest = json.loads((front_only / "face.json").read_text())
        for p in manifest["peris"]:
            p.pop("side", None)
            p.pop("side_source", None)
        (front_only / "face.json").write_text(json.dumps(manifest, indent=2))
        front = render("smile-turn.fap", tmp / "turn-front", "--model", str(front_only))
        both = render("smile-turn.fap", tmp / "turn-both")
        rows = [side_by_side(f, b) for f, b in zip(front, both)]
        stack(rows + [zoom(rows[1], (0.3, 0.45, 0.75, 0.8))], HERE / "smile-turn.png")
        live_link_take(tmp)
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
