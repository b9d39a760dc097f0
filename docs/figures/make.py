#!/usr/bin/env python3
"""Re-makes the README's figures: `python3 docs/figures/make.py` from the repository root, after
`cargo build --release`. Each figure is `facecast render --compare` (without PERIs on the left, with
them on the right) of a .fap file here, frames stacked top to bottom; `smile-turn.png` compares
front-only PERIs (the face with its side views taken out) with the front + side blend instead. The
zoomed rows are 2x crops of the same renders. `livelink-take.png` is frames of the real Live Link
Face takes in `../shared/samples/arkit/` (converted by `facecast fap convert`), side by side.
`mouth.png` sets real photo frames (py-feat's clips: a laugh with the mouth open from
`WolfgangLanger_Pexels.mp4` in the assets cache, a broad laugh from the webcam test's
`tests/fixtures/camera/single_face.mjpeg`) beside the engine's render (`open-mouth.fap`,
`laugh.fap`) and the browser's (the studio page in headless Chromium, `clients/web/e2e/
figure-faces.mjs`, against `facecast serve`); `gaze.png` is `gaze.fap` in the engine and the
browser, beside a photo of a look to the side (the open-mouth frame). `FACECAST` and
`ASSETS_CACHE` override where the binary and the cache are. Needs Pillow (to stack and crop),
ffmpeg (the clips' frames), node and Chromium (`CHROMIUM`, default /usr/bin/chromium); without
Chromium the browser panels are left out, and without the cache the open-mouth photo, saying so."""

import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
FACECAST = Path(os.environ.get("FACECAST", ROOT / "target" / "release" / "facecast"))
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


CLIP = ROOT / "tests" / "fixtures" / "camera" / "single_face.mjpeg"
# The clip starts with 84 calibration frames (its README), then the py-feat clip's frames 0-71.
CLIP_LEAD = 84
# py-feat's second clip, where tools/assets/landmarks.py leaves it (tools/assets/README.md).
CACHE = Path(os.environ.get("ASSETS_CACHE", ROOT / "target" / "assets-cache"))
WOLFGANG = CACHE / "WolfgangLanger_Pexels.mp4"
# Photo sources: the video, the index of its first frame that is the py-feat clip's frame 0, and a
# square around the face in its 640x360 frames.
PHOTOS = {"single_face": (CLIP, CLIP_LEAD, (170, 20, 470, 320)), "wolfgang": (WOLFGANG, 0, (250, 0, 610, 360))}
# (fap file, photo source, its frame, what it shows): a laugh with the mouth open, a broad laugh.
MOUTH_FRAMES = [("open-mouth.fap", "wolfgang", 285, "open mouth"), ("laugh.fap", "single_face", 40, "laugh")]
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


def photo(tmp: Path, source: str, frame: int) -> Image.Image | None:
    """Frame `frame` of a py-feat clip, the face cropped and scaled to a panel; None if absent."""
    video, lead, box = PHOTOS[source]
    if not video.exists():
        print(f"{video} is absent: the {source} photo panel is left out")
        return None
    out = tmp / f"{source}-{frame}.png"
    subprocess.run(["ffmpeg", "-y", "-loglevel", "error", "-i", str(video), "-vf", f"select=eq(n\\,{lead + frame})",
                    "-vsync", "0", "-frames:v", "1", str(out)], check=True)
    return Image.open(out).convert("RGB").crop(box).resize((SIZE, SIZE), Image.LANCZOS)


def fap_values(fap: str) -> list[list[int]]:
    """The FAPs of a one-frame .fap text file here: `[[n, value], ...]`."""
    lines = [l for l in (HERE / fap).read_text().splitlines() if l.strip() and not l.startswith("#")]
    mask = [int(v) for v in lines[1].split()]
    values = [int(v) for v in lines[2].split()][1:]
    return [[n + 1, v] for n, v in zip([n for n, m in enumerate(mask) if m], values)]


def browser(tmp: Path, faps: list[str]) -> dict[str, Image.Image] | None:
    """Each one-frame .fap drawn by the studio page (the browser's own deform.js and WebGL)."""
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} is absent: the browser panels are left out")
        return None
    frames = [{"name": Path(f).stem, "faps": fap_values(f)} for f in faps]
    (tmp / "frames.json").write_text(json.dumps(frames))
    server = subprocess.Popen([str(FACECAST), "serve", "--bind", "127.0.0.1:0"], stdout=subprocess.PIPE, text=True)
    try:
        url = token = None
        while url is None or token is None:
            line = server.stdout.readline()
            if not line:
                raise RuntimeError("facecast serve stopped before it said where it serves")
            if m := re.search(r"serving on (http://\S+?)/? ", line):
                url = m.group(1)
            if m := re.search(r"join token is (\w+)", line):
                token = m.group(1)
        shots = tmp / "browser"
        run = subprocess.run(["node", str(ROOT / "clients" / "web" / "e2e" / "figure-faces.mjs"), CHROMIUM, url, "demo",
                              token, str(shots), str(tmp / "frames.json")], check=True, capture_output=True, text=True)
        result = json.loads(run.stdout.strip().splitlines()[-1])
        if result.get("failure") or result.get("errors"):
            raise RuntimeError(f"the studio page failed: {result.get('failure')} {result.get('errors')}")
        for asked, drawn in zip(frames, result["frames"]):
            wrong = [(n, v) for n, v in asked["faps"] if drawn["shown"]["values"][n] != v]
            if wrong:
                raise RuntimeError(f"the studio drew {asked['name']} without {wrong} (a slider's range?)")
        return {f["name"]: Image.open(shots / f"{f['name']}.png").convert("RGB").resize((SIZE, SIZE), Image.LANCZOS)
                for f in frames}
    finally:
        server.terminate()
        server.wait()


def labelled(panels: list[tuple[str, Image.Image]]) -> Image.Image:
    """Panels side by side, each with its caption above it."""
    row = Image.new("RGB", (SIZE * len(panels), SIZE + 18), (36, 40, 52))
    draw = ImageDraw.Draw(row)
    for k, (caption, image) in enumerate(panels):
        row.paste(image, (k * SIZE, 18))
        draw.text((k * SIZE + 6, 3), caption, fill=(220, 220, 220))
    return row


def mouth_and_gaze(tmp: Path) -> None:
    drawn = browser(tmp, [f for f, _, _, _ in MOUTH_FRAMES] + ["gaze.fap"])
    rows = []
    for fap, source, k, what in MOUTH_FRAMES:
        panels = []
        if (picture := photo(tmp, source, k)) is not None:
            panels.append((f"photo: {what} ({source} {k})", picture))
        panels.append((f"engine: {fap}", render(fap, tmp / Path(fap).stem)[0]))
        if drawn:
            panels.append((f"browser: {fap}", drawn[Path(fap).stem]))
        rows.append(labelled(panels))
    stack(rows, HERE / "mouth.png")
    # The open-mouth photo also looks up and to her own left, as gaze.fap turns the eyes (her head is
    # turned a little too).
    panels = [("engine: gaze.fap", render("gaze.fap", tmp / "gaze")[0])]
    if (picture := photo(tmp, "wolfgang", 285)) is not None:
        panels.insert(0, ("photo: a look to her left (wolfgang 285)", picture))
    if drawn:
        panels.append(("browser: gaze.fap", drawn["gaze"]))
    stack([labelled(panels)], HERE / "gaze.png")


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
        mouth_and_gaze(tmp)
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
