"""Execute the notebooks into an output folder: ``python notebooks/execute.py --out DIR [--fast]``.

The notebooks are committed without outputs; this writes executed copies (``DIR/<name>.ipynb``)
and the figures they save (``NOTEBOOK_OUT=DIR``) into ``DIR``. ``--fast`` sets ``NOTEBOOK_FAST=1``
(coarse grids, short runs: what the test suite runs). Open the executed copies with Jupyter or
any notebook viewer. Under ``DRAKE_ALLOW_NETWORK=none`` (the test suite's setting) the notebooks
run with ``DRAKE_ALLOW_NETWORK=meshcat``: their playground cells serve Meshcat on localhost; no
other network use is allowed.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def notebooks() -> list:
    return sorted(HERE.glob("*.ipynb"))


def execute(path: Path, out: Path, *, fast: bool = False, timeout: int = 1800):
    """Run notebook ``path`` top to bottom with figures written to ``out``; returns the executed
    notebook (``nbformat`` node). Raises ``nbclient``'s CellExecutionError on the first error."""
    import nbclient
    import nbformat

    out = Path(out).resolve()   # the kernel runs in ``out``: a relative NOTEBOOK_OUT would nest out/out
    out.mkdir(parents=True, exist_ok=True)
    saved = {k: os.environ.get(k) for k in ("NOTEBOOK_FAST", "NOTEBOOK_OUT", "MPLBACKEND", "DRAKE_ALLOW_NETWORK")}
    os.environ.update(NOTEBOOK_OUT=str(out), MPLBACKEND="Agg")
    if os.environ.get("DRAKE_ALLOW_NETWORK") == "none":   # the playground cells serve Meshcat on localhost: only
        os.environ["DRAKE_ALLOW_NETWORK"] = "meshcat"      # that is allowed (package downloads stay off)
    if fast:
        os.environ["NOTEBOOK_FAST"] = "1"
    else:
        os.environ.pop("NOTEBOOK_FAST", None)
    try:
        nb = nbformat.read(path, as_version=4)
        nbclient.NotebookClient(nb, timeout=timeout, kernel_name="python3",
                                resources={"metadata": {"path": str(out)}}).execute()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return nb


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder (created if needed)")
    parser.add_argument("--fast", action="store_true", help="coarse settings (NOTEBOOK_FAST=1)")
    parser.add_argument("names", nargs="*", help="notebook names (default: all)")
    args = parser.parse_args(argv)
    import nbformat

    out = Path(args.out)
    chosen = [p for p in notebooks() if not args.names or p.stem in args.names]
    for path in chosen:
        print(f"executing {path.name} ...", flush=True)
        nb = execute(path, out, fast=args.fast)
        nbformat.write(nb, out / path.name)
        print(f"  wrote {out / path.name}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
