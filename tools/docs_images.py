"""Regenerate the docs site's figures (``docs/images/*.png``) from real, seeded robcal runs.

    python tools/docs_images.py              # writes docs/images/ (about a minute, two cores)
    python tools/docs_images.py --keep runs  # and keeps the runs' folders in ./runs (new)
    python tools/docs_images.py --check      # runs nothing: images named, present, small

Three campaigns, each run through the command line exactly as a user would run it (``python
-m robcal.cli``, ``COLUMNS=80``), each command's exit status checked:

- **good**: a simulated ER20-C10 draw-wire campaign at the noise floor (the paper's Table 2
  errors, 200 random poses, +-0.02 mm uniform noise)::

      robcal simulate --robot er20_c10 --errors paper --poses 200 --seed 0 --out good-data
      robcal calibrate --robot er20_c10 --data good-data/data.csv --out good      # exit 0

- **trajectory**: a campaign recorded along a short continuous path with a smooth error no
  geometric model has (``--path trajectory``); robcal refuses its model::

      robcal simulate --path trajectory --poses 1000 --errors paper --out path-data
      robcal calibrate --robot er20_c10 --data path-data/data.csv --split blocked \\
          --out trajectory                                                      # exit 1

- **wrong robot**: a UR5's distances calibrated as a UR10; robcal refuses its model and
  names the UR5::

      robcal simulate --robot ur5 --poses 120 --seed 1 --out ur5-data
      robcal calibrate --robot ur10 --data ur5-data/data.csv --out wrong-robot    # exit 1

It copies the report's own plots (``good-*.png``, ``trajectory-*.png``) and takes screenshots
of the top of each ``report.html`` with headless Chromium (``report.png`` of the good one, which
the README shows; ``trajectory-report.png``, ``wrong-robot-report.png``). Every image is
shrunk with Pillow (matplotlib's own dependency) to at most :data:`MAX_WIDTH` pixels wide,
with a 256-colour palette when it is over :data:`FULL_COLOUR_BYTES` in full colour; the script
fails if one is over :data:`MAX_BYTES` or all over :data:`MAX_TOTAL`, and only then leaves the
old images in place. Without Chromium (``--chromium PATH``, default ``/usr/bin/chromium``) it
stops before writing anything. The repository's ``.gitignore`` ignores ``*.png``: commit
regenerated images with ``git add -f docs/images/*.png``.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageOps

REPO = Path(__file__).resolve().parent.parent
IMAGES = REPO / "docs" / "images"
#: Each image at most this wide (pixels: a 1200-pixel screenshot and its frame) ...
MAX_WIDTH = 1210
#: ... and this large (bytes); all of them together at most MAX_TOTAL.
MAX_BYTES = 250_000
MAX_TOTAL = 1_500_000
#: An image larger than this in full colour is saved with a 256-colour palette.
FULL_COLOUR_BYTES = 150_000

#: (name, commands, the calibration's expected exit status)
CAMPAIGNS: tuple[tuple[str, list[list[str]], int], ...] = (
    ("good", [
        ["simulate", "--robot", "er20_c10", "--errors", "paper", "--poses", "200", "--seed", "0",
         "--out", "good-data"],
        ["calibrate", "--robot", "er20_c10", "--data", "good-data/data.csv", "--out", "good"],
    ], 0),
    ("trajectory", [
        ["simulate", "--path", "trajectory", "--poses", "1000", "--errors", "paper", "--out",
         "path-data"],
        ["calibrate", "--robot", "er20_c10", "--data", "path-data/data.csv", "--split",
         "blocked", "--out", "trajectory"],
    ], 1),
    ("wrong-robot", [
        ["simulate", "--robot", "ur5", "--poses", "120", "--seed", "1", "--out", "ur5-data"],
        ["calibrate", "--robot", "ur10", "--data", "ur5-data/data.csv", "--out", "wrong-robot"],
    ], 1),
)  # fmt: skip

#: The report plots copied, per campaign (file names in the calibration's --out folder).
PLOTS = {
    "good": ("validation_histograms", "error_per_pose", "singular_values", "residual_structure",
             "predicted_error", "tool_points_3d"),
    "trajectory": ("residual_structure", "predicted_error", "error_per_pose"),
    "wrong-robot": (),
}  # fmt: skip
#: Screenshots: (campaign, image name, window height in pixels; the width is 1200).
SHOTS = (("good", "report", 1400), ("trajectory", "trajectory-report", 900),
         ("wrong-robot", "wrong-robot-report", 900))  # fmt: skip


def robcal(args: list[str], cwd: Path) -> int:
    """Run ``robcal ARGS`` in ``cwd`` (this tree's robcal, 80 columns); its exit status."""
    env = dict(os.environ, COLUMNS="80")
    env["PYTHONPATH"] = str(REPO / "src") + os.pathsep + env.get("PYTHONPATH", "")
    print("robcal " + " ".join(args), flush=True)
    proc = subprocess.run([sys.executable, "-m", "robcal.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True)  # fmt: skip
    if proc.returncode not in (0, 1):
        sys.stderr.write(proc.stdout + proc.stderr)
    return proc.returncode


def run_campaigns(work: Path) -> None:
    """Every campaign's commands in ``work``; a simulation must exit 0, a calibration as
    :data:`CAMPAIGNS` expects."""
    for name, commands, expected in CAMPAIGNS:
        for args in commands:
            want = expected if args[0] == "calibrate" else 0
            code = robcal(args, work)
            if code != want:
                raise SystemExit(f"{name}: `robcal {' '.join(args)}` exited {code}, not {want}")


def screenshot(chromium: str, html: Path, png: Path, height: int) -> None:
    """The top ``height`` pixels of ``html`` in a 1200-pixel-wide headless Chromium window,
    framed in grey."""
    args = [chromium, "--headless", "--disable-gpu", "--hide-scrollbars", f"--screenshot={png}",
            f"--window-size=1200,{height}", html.resolve().as_uri()]  # fmt: skip
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        args.insert(1, "--no-sandbox")  # Chromium refuses to run as root with its sandbox
    subprocess.run(args, check=True, capture_output=True, timeout=120)
    if not png.exists():
        raise SystemExit(f"chromium wrote no screenshot of {html}")
    with Image.open(png) as shot:  # a grey frame: the page's white would merge with the docs'
        framed = ImageOps.expand(shot.convert("RGB"), border=2, fill=(150, 150, 150))
    framed.save(png)


def shrink(source: Path, target: Path) -> int:
    """``source`` at most :data:`MAX_WIDTH` wide, as an optimized PNG at ``target`` (in full
    colour when that is under :data:`FULL_COLOUR_BYTES`, else a 256-colour palette, which
    bands smooth colour scales); its size in bytes."""
    with Image.open(source) as img:
        rgb = img.convert("RGB")
    if rgb.width > MAX_WIDTH:
        height = round(rgb.height * MAX_WIDTH / rgb.width)
        rgb = rgb.resize((MAX_WIDTH, height), Image.Resampling.LANCZOS)
    rgb.save(target, optimize=True)
    if target.stat().st_size > FULL_COLOUR_BYTES:
        rgb.quantize(colors=256).save(target, optimize=True)
    return target.stat().st_size


def make_images(work: Path, chromium: str) -> dict[str, int]:
    """Run the campaigns in ``work`` and write the images into a folder of ``work``; the
    images' sizes by file name."""
    run_campaigns(work)
    raw, shrunk = work / "raw", work / "images"
    raw.mkdir()
    shrunk.mkdir()
    for name, plots in PLOTS.items():
        for plot in plots:
            shutil.copy(work / name / f"{plot}.png", raw / f"{name}-{plot}.png")
    for name, image, height in SHOTS:
        screenshot(chromium, work / name / "report.html", raw / f"{image}.png", height)
    return {p.name: shrink(p, shrunk / p.name) for p in sorted(raw.glob("*.png"))}


def check(images: Path = IMAGES) -> list[str]:
    """What is wrong with the committed images, without running anything: an image a page of
    ``docs/`` (or README.md) names that is missing, an image no page names, one over
    :data:`MAX_BYTES`, all over :data:`MAX_TOTAL`."""
    pages = [*sorted((REPO / "docs").rglob("*.md")), REPO / "README.md"]
    named = {m for p in pages for m in re.findall(r"images/([\w.-]+\.png)", p.read_text())}
    have = {p.name: p.stat().st_size for p in images.glob("*.png")}
    problems = [f"{n}: named by a page, not in {images}" for n in sorted(named - set(have))]
    problems += [f"{n}: no page names it" for n in sorted(set(have) - named)]
    problems += [f"{n}: {s} bytes, over {MAX_BYTES}" for n, s in have.items() if s > MAX_BYTES]
    if sum(have.values()) > MAX_TOTAL:
        problems.append(f"{sum(have.values())} bytes in all, over {MAX_TOTAL}")
    return problems


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chromium", default="/usr/bin/chromium", help="Chromium's path")
    parser.add_argument("--keep", type=Path, help="keep the runs' folders here")
    parser.add_argument("--out", type=Path, default=IMAGES, help="where the images go")
    parser.add_argument("--check", action="store_true",
                        help="only check the committed images: named, present, small")  # fmt: skip
    a = parser.parse_args(argv)
    if a.check:
        problems = check(a.out)
        if problems:
            raise SystemExit("\n".join(problems))
        print(f"{a.out}: every image named by a page, within the size limits")
        return
    if shutil.which(a.chromium) is None:
        raise SystemExit(f"{a.chromium}: no Chromium there (--chromium PATH)")
    with tempfile.TemporaryDirectory(prefix="robcal-docs-images-") as tmp:
        work = Path(tmp) if a.keep is None else a.keep.resolve()
        if work != Path(tmp) and work.exists() and any(work.iterdir()):
            raise SystemExit(f"{work}: not empty (--keep takes a new or empty folder)")
        work.mkdir(parents=True, exist_ok=True)
        sizes = make_images(work, a.chromium)
        big = {n: s for n, s in sizes.items() if s > MAX_BYTES}
        if big or sum(sizes.values()) > MAX_TOTAL:
            raise SystemExit(f"images too large: {big or sum(sizes.values())} bytes")
        a.out.mkdir(parents=True, exist_ok=True)
        for old in a.out.glob("*.png"):
            old.unlink()
        for name in sizes:
            shutil.copy(work / "images" / name, a.out / name)
    for name, size in sizes.items():
        print(f"{size / 1000:7.1f} kB  {a.out / name}")
    print(f"{sum(sizes.values()) / 1000:7.1f} kB  in all")


if __name__ == "__main__":
    main()
