"""Render the benchmark records (``benchmarks/record.py``) as the docs' tables and the figure.

From the committed reference records ``benchmarks/results/*.json`` (no options) it rewrites

* the README's summary: what lies between ``<!-- benchmarks:start -->`` and ``<!-- benchmarks:end -->``
  in README.md (at most ``MAX_SUMMARY_ROWS`` rows: ``SUMMARY``);
* the docs' benchmark page ``docs/benchmarks.md`` (``benchmarks/page.md``, its template, with every
  figure, its ceilings, the machine, the date and the figure);
* the figure ``docs/benchmarks.png``: each diagram's real-time factor beside its skeleton ceiling
  and its bare plant, naming the CPU, the cores and the pydrake version.

``--results DIR --out DIR`` renders fresh records (``make benchmarks``: ``out/benchmarks``) into
``DIR/benchmarks.png`` and ``DIR/benchmarks.md`` instead, leaving README and docs alone.
``--check`` writes nothing and exits 1 when README.md or docs/benchmarks.md differ from what the
records give. The rendering is a pure function of the records (``summary_block``, ``page``):
``tests/test_benchmarks_report.py`` compares the committed files with it.

Run: ``python benchmarks/report.py [--results DIR] [--out DIR] [--check]``.
"""
from __future__ import annotations

import argparse
import re
import sys
import textwrap
from pathlib import Path

from record import RTF, load_all

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
TEMPLATE = ROOT / "benchmarks" / "page.md"
README = ROOT / "README.md"
PAGE = ROOT / "docs" / "benchmarks.md"
FIGURE = ROOT / "docs" / "benchmarks.png"
START, END = "<!-- benchmarks:start -->", "<!-- benchmarks:end -->"
MAX_SUMMARY_ROWS = 8

#: the README's rows: (benchmark, figure name, what it is in a few words)
SUMMARY = (
    ("dribbling_1dof", "fig20_exact_rtf", "1-DoF dribbling diagram (Fig. 20)"),
    ("esp", "impact_esp+_rtf", "5-DoF elastic arm + ESP+ at 1 kHz, impact"),
    ("esp", "tick_esp+_stencil", "ESP+ controller, one 1 ms tick"),
    ("catching", "p3_cold_solve", "catch plan P3, cold solve"),
    ("catching", "mc_relative_events", "relative-model Monte Carlo, one core"),
    ("catching", "online_trial_rtf", "online catching trial (camera, estimator, re-planning)"),
    ("dribbling_arm", "arm_full_rtf", "6-DoF flexible-joint arm dribbling"),
    ("dribbling_elastic_arm", "elastic_arm_rtf", "elastic-arm dribbling (ESP+, fingers hand)"),
)
#: short names of the diagrams in the figure (else the figure's label, wrapped)
SHORT = {
    ("dribbling_1dof", "fig20_exact_rtf"): "1-DoF dribbling, exact ball",
    ("dribbling_1dof", "fig20_hybrid_rtf"): "1-DoF dribbling, hybrid ball",
    ("esp", "impact_esp_rtf"): "elastic arm + ESP, impact",
    ("esp", "impact_esp+_rtf"): "elastic arm + ESP+, impact",
    ("esp", "impact_tomei_rtf"): "elastic arm + Tomei PD, impact",
    ("catching", "online_trial_rtf"): "online catching trial",
    ("dribbling_arm", "arm_full_rtf"): "6-DoF arm dribbling",
    ("dribbling_elastic_arm", "elastic_arm_rtf"): "elastic-arm dribbling",
}
#: the order of the page's tables
ORDER = ("dribbling_1dof", "esp", "catching", "catching_latency", "dribbling_arm", "dribbling_arm_spread",
         "dribbling_elastic_arm")


def fmt(value: float | None, unit: str) -> str:
    """A figure as the tables print it: three significant digits at most, the unit attached."""
    if value is None:
        return "-"
    if unit == RTF:
        return f"{value:.2f}x" if value < 10 else f"{value:.1f}x"
    if value >= 100:
        text = f"{value:.0f}"
    elif value >= 10:
        text = f"{value:.1f}"
    else:
        text = f"{value:.3g}" if value >= 0.01 else f"{value:.2g}"
    return f"{text} {unit}"


def _detail(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_detail(v) for v in value)
    return str(value)


def _cell(text: str) -> str:
    """A markdown table cell: pipes escaped, no line breaks."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _wrap(text: str) -> str:
    """A paragraph wrapped at 100 characters (as the README's prose), code spans and links unbroken."""
    return textwrap.fill(text, 100, break_long_words=False, break_on_hyphens=False) + "\n"


def _figures(docs: dict) -> dict:
    return {(b, f["name"]): f for b, doc in docs.items() for f in doc["figures"]}


def _ordered(docs: dict) -> list[str]:
    return [b for b in ORDER if b in docs] + sorted(b for b in docs if b not in ORDER)


def machine(docs: dict) -> dict:
    """What the records share: CPU, cores, pydrake, Python (each a sorted list of the values found),
    the dates (first, last) and the load averages (least and largest 1-min load at a run's start or end)."""
    figs = [f for doc in docs.values() for f in doc["figures"]]
    loads = [f[k][0] for f in figs for k in ("load_start", "load_end") if f[k]]
    return {"cpu": sorted({f["cpu_model"] for f in figs}), "cores": sorted({f["cores"] for f in figs}),
            "pydrake": sorted({f["pydrake"] for f in figs}), "python": sorted({f["python"] for f in figs}),
            "dates": (min(f["date"] for f in figs)[:10], max(f["date"] for f in figs)[:10]),
            "load": (min(loads), max(loads)) if loads else None}


def machine_line(docs: dict) -> str:
    m = machine(docs)
    dates = m["dates"][0] if m["dates"][0] == m["dates"][1] else f"{m['dates'][0]} to {m['dates'][1]}"
    load = (f", shared with other jobs: 1-min load {m['load'][0]:.1f}-{m['load'][1]:.1f}"
            if m["load"] else "")
    return (f"{' / '.join(m['cpu'])}, {' / '.join(map(str, m['cores']))} cores{load}; "
            f"pydrake {' / '.join(m['pydrake'])}, Python {' / '.join(m['python'])}; {dates}")


def summary_block(docs: dict) -> str:
    """The README's summary (what goes between the markers, without them)."""
    if len(SUMMARY) > MAX_SUMMARY_ROWS:
        raise ValueError(f"SUMMARY has {len(SUMMARY)} rows; the README shows at most {MAX_SUMMARY_ROWS}")
    figs = _figures(docs)
    missing = [(b, n) for b, n, _ in SUMMARY if (b, n) not in figs]
    if missing:
        raise ValueError(f"the README's summary names figures the records lack: {missing}")
    rows = ["| benchmark | measured | skeleton ceiling | bare plant | target |", "|---|---|---|---|---|"]
    for b, name, short in SUMMARY:
        f = figs[b, name]
        rows.append(f"| {_cell(short)} | {fmt(f['value'], f['unit'])} | {fmt(f['skeleton'], f['unit'])} | "
                    f"{fmt(f['bare_plant'], f['unit'])} | {_cell(f['target'] or '-')} |")
    note = (f"One process on {machine_line(docs)}. Real-time factors are simulated over wall time; the "
            "skeleton is the same diagram with Python callbacks that do nothing (the ceiling of the design "
            "in pydrake), the bare plant the plant alone. Every figure, what bounds each diagram and how "
            "to measure them again: [docs/benchmarks.md](docs/benchmarks.md) (generated by "
            "`benchmarks/report.py` from `benchmarks/results/*.json`).")
    return "\n".join(rows) + "\n\n" + _wrap(note)


def table(doc: dict) -> str:
    """The full table of one record file: every figure, its ceilings, target and details."""
    rows = ["| figure | measured | skeleton ceiling | bare plant | target | details |", "|---|---|---|---|---|---|"]
    for f in doc["figures"]:
        details = "; ".join(f"{k} {_detail(v)}" for k, v in f["details"].items())
        rows.append(f"| {_cell(f['label'])} (`{f['name']}`) | {fmt(f['value'], f['unit'])} | "
                    f"{fmt(f['skeleton'], f['unit'])} | {fmt(f['bare_plant'], f['unit'])} | "
                    f"{_cell(f['target'] or '-')} | {_cell(details)} |")
    first = doc["figures"][0]
    loads = [first[k] for k in ("load_start", "load_end") if first[k]]
    load = ", load " + " -> ".join("/".join(f"{x:.2f}" for x in v) for v in loads) + " (1/5/15 min)" if loads else ""
    settings = "settings: " + ", ".join(f"{k} {_detail(v)}" for k, v in doc["settings"].items())
    command = re.sub(r"\s--out(=|\s+)\S+", "", doc["command"])   # where the record was written
    return "\n".join(rows) + "\n\n" + _wrap(
        f"`{command}` ({settings}): run {first['date']}, took {doc['wall_time_s']:.0f} s; "
        f"{first['cpu_model']}, {first['cores']} cores{load}; pydrake {first['pydrake']}.")


_PLACEHOLDER = re.compile(r"\{\{\s*(\w+)(?:\s+([\w.+-]+))?(?:\s+([\w.+-]+))?\s*\}\}")


def page(docs: dict, template: str, image: str = "benchmarks.png", *, strict: bool = True,
         source: str = "benchmarks/results/*.json") -> str:
    """The benchmark page: ``template`` with its placeholders filled from the records:
    ``{{ machine }}``, ``{{ source }}`` (where the records are, ``source``), ``{{ figure }}`` (the image ``image``), ``{{ table BENCHMARK }}``,
    ``{{ value BENCHMARK NAME }}``, ``{{ skeleton BENCHMARK NAME }}`` and
    ``{{ bare_plant BENCHMARK NAME }}`` (one figure's number as the tables print it). Every record
    must appear in a ``{{ table }}``. ``strict=False`` (a folder of fresh records, some scripts not
    run): a table or figure the records lack is said to be missing instead of raising."""
    figs = _figures(docs)
    tabled = set()

    def fill(m):
        kind, a, b = m.group(1), m.group(2), m.group(3)
        if kind == "machine":
            return machine_line(docs)
        if kind == "source":
            return source
        if kind == "figure":
            return (f"![Real-time factor of each diagram beside its skeleton ceiling and bare plant, on "
                    f"{machine_line(docs)}]({image})")
        if kind == "table":
            if a not in docs and not strict:
                return f"*No record of `benchmarks/{a}.py` in this folder.*\n"
            if a not in docs:
                raise ValueError(f"the page's template asks for the table of {a!r}; records: {sorted(docs)}")
            tabled.add(a)
            return table(docs[a])
        if kind in ("value", "skeleton", "bare_plant"):
            if (a, b) not in figs and not strict:
                return "(not measured)"
            if (a, b) not in figs:
                raise ValueError(f"the page's template names the figure {a} {b}, which the records lack")
            f = figs[a, b]
            if f[kind] is None:
                raise ValueError(f"the page's template asks for the {kind} of {a} {b}, which has none")
            return fmt(f[kind], f["unit"])
        raise ValueError(f"unknown placeholder {m.group(0)!r} in the page's template")

    text = _PLACEHOLDER.sub(fill, re.sub(r"<!-- template:.*?-->\n", "", template, flags=re.DOTALL))
    left = [b for b in docs if b not in tabled]
    if left:
        raise ValueError(f"the page's template has no {{{{ table }}}} for the records {left}")
    return text


def figure(docs: dict, path: str | Path) -> Path:
    """Draw each diagram's real-time factor beside its skeleton ceiling and bare plant (the
    real-time-factor figures that have either), log scale, the machine in the title; save ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [(b, f) for b in _ordered(docs) for f in docs[b]["figures"]
            if f["unit"] == RTF and (f["skeleton"] is not None or f["bare_plant"] is not None)]
    if not rows:
        raise ValueError("no real-time factor with a skeleton or bare-plant ceiling in the records")
    series = (("value", "diagram", "#1f4e79"), ("skeleton", "its skeleton (ceiling of the design)", "#7fb3d5"),
              ("bare_plant", "bare plant", "#b0b0b0"))
    h = 0.26
    fig, ax = plt.subplots(figsize=(9.0, 0.72 * len(rows) + 1.9))
    for k, (key, label, colour) in enumerate(series):
        ys = [i + (k - 1) * h for i in range(len(rows))]
        vals = [f[key] for _, f in rows]
        ax.barh([y for y, v in zip(ys, vals) if v is not None], [v for v in vals if v is not None], height=h,
                color=colour, label=label)
        for y, v in zip(ys, vals):
            if v is not None:
                ax.text(v * 1.04, y, fmt(v, RTF), va="center", fontsize=8)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([SHORT.get((b, f["name"]), textwrap.fill(f["label"], 32)) for b, f in rows], fontsize=9)
    ax.invert_yaxis()
    ax.set_xscale("log")
    values = [f[key] for _, f in rows for key, _, _ in series if f[key] is not None]
    ax.set_xlim(min(values) / 1.6, max(values) * 2.2)
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.text(1.0, 0.005, " real time", fontsize=8, va="bottom", transform=ax.get_xaxis_transform())
    ax.set_xlabel("real-time factor (simulated time / wall time, one process, log scale)")
    m = machine(docs)
    ax.set_title(f"Real-time factor: each diagram, its skeleton and its bare plant\n"
                 f"{' / '.join(m['cpu'])}, {' / '.join(map(str, m['cores']))} cores, pydrake "
                 f"{' / '.join(m['pydrake'])}, {m['dates'][1]}"
                 + (f", 1-min load {m['load'][0]:.1f}-{m['load'][1]:.1f} (shared machine)" if m["load"] else ""),
                 fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(axis="x", which="both", alpha=0.25)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def readme_with(readme: str, block: str) -> str:
    """``readme`` with what lies between the markers replaced by ``block``."""
    if readme.count(START) != 1 or readme.count(END) != 1 or readme.index(START) > readme.index(END):
        raise ValueError(f"README.md must hold {START!r} once, then {END!r} once")
    head, rest = readme.split(START)
    _, tail = rest.split(END)
    return f"{head}{START}\n{block}{END}{tail}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(RESULTS), help="folder of the records (default benchmarks/results)")
    ap.add_argument("--out", default=None,
                    help="write DIR/benchmarks.png and DIR/benchmarks.md there instead of README.md and docs/")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if README.md or docs/benchmarks.md differ from the records'")
    args = ap.parse_args(argv)
    docs = load_all(args.results)
    template = TEMPLATE.read_text()
    if args.out:
        out = Path(args.out)
        print(f"wrote {figure(docs, out / 'benchmarks.png')}")
        (out / "benchmarks.md").write_text(page(docs, template, strict=False, source=f"{args.results}/*.json"))
        print(f"wrote {out / 'benchmarks.md'}")
        return 0
    readme, text = readme_with(README.read_text(), summary_block(docs)), page(docs, template)
    if args.check:
        stale = [str(p.relative_to(ROOT)) for p, t in ((README, readme), (PAGE, text)) if p.read_text() != t]
        if stale:
            print(f"not what {args.results} gives: {', '.join(stale)} (run python benchmarks/report.py)")
            return 1
        return 0
    README.write_text(readme)
    PAGE.write_text(text)
    print(f"wrote {README.relative_to(ROOT)} (summary), {PAGE.relative_to(ROOT)}, "
          f"{figure(docs, FIGURE).relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
