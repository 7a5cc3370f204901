"""Regenerate the figures of the documentation site (``docs/_static/figures/``) from the project.

The site shows every reproduced figure as an image. The images are committed (small PNGs) so
that ``make docs`` stays fast (about a minute) and needs neither the network nor a long
simulation; this script makes them again from the project's own CLI commands (and, for the
online catch that no command draws, from the library function the catching notebook uses):

    python docs/make_figures.py            # every figure (about 15 minutes on 2 cores)
    python docs/make_figures.py esp-gains  # only the figures of these commands

Each command runs with its shipped scenario (its defaults) into a temporary folder; every PNG it
writes is copied here, scaled to at most ``MAX_WIDTH`` pixels wide and stored with a 256-colour
palette (a few tens of kB each). Run it after a change that alters a figure, and commit the PNGs.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "_static" / "figures"
MAX_WIDTH = 1100

#: (command, extra arguments): the CLI runs whose PNGs the pages show
RUNS = (
    ("dribble-1dof", ()),
    ("dribble-cycle", ()),
    ("esp-gains", ()),
    ("esp-impact", ()),
    ("esp-tracking", ()),
    ("catch-theory", ()),
    ("catch-plan", ()),
    ("throw-and-catch", ()),
    ("catch-monte-carlo", ("--trials", "80")),
    ("catch-arm", ("--set", "throw.d_azimuth_deg=30.0")),
    ("catch-arm-table", ("--trials", "20")),
    ("dribble-arm", ("--case", "all")),
    ("dribble-elastic-arm", ()),
)
#: figures drawn by a library function (name -> code run with OUT set to the output folder)
EXTRA = {
    "online-catch": (
        "from diagrams.catching.online import ThrowSpread, run_online_catch\n"
        "from diagrams.catching.figures import plot_online_catch\n"
        "off = run_online_catch(throw=ThrowSpread(), replan=False, seed=1)\n"
        "on = run_online_catch(throw=ThrowSpread(), replan=True, seed=1)\n"
        "plot_online_catch(off, on, OUT + '/online_catch.png')\n"),
}


def shrink(src: Path, dst: Path) -> None:
    """``src`` scaled to at most MAX_WIDTH pixels wide, saved to ``dst`` as a palette PNG."""
    from PIL import Image

    with Image.open(src) as im:
        im = im.convert("RGB")
        if im.width > MAX_WIDTH:
            im = im.resize((MAX_WIDTH, round(im.height * MAX_WIDTH / im.width)), Image.LANCZOS)
        im.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(dst, optimize=True)


def main(argv=None) -> int:
    names = [r[0] for r in RUNS] + list(EXTRA)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("only", nargs="*", choices=names + [[]], help="commands to run (default: all)")
    args = ap.parse_args(argv)
    wanted = set(args.only or names)
    FIGURES.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLBACKEND="Agg", DRAKE_ALLOW_NETWORK="none",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            if name not in wanted:
                continue
            out = Path(tmp) / name
            out.mkdir()
            t0 = time.perf_counter()
            if name in EXTRA:
                cmd = [sys.executable, "-c", f"OUT = {str(out)!r}\n" + EXTRA[name]]
            else:
                extra = dict(RUNS)[name]
                cmd = [sys.executable, "-m", "diagrams", name, "--out", str(out), *extra]
            subprocess.run(cmd, check=True, env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
            pngs = sorted(out.glob("*.png"))
            for png in pngs:
                shrink(png, FIGURES / png.name)
            print(f"{name}: {len(pngs)} figures in {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
