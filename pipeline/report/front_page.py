"""results/<study>/front.html: a self-contained interactive page for choosing a front design.

The page renders what front.csv and picks.json hold and computes nothing of its own: a 3-D
view of the first three objectives and every pairwise projection, colour by any numeric
column, a hover with the design and every other column, a min/max box per objective (and
per listed filterable column front.csv has, e.g. tau_peak) with a live count, the knee
points, the pseudo-weight design and the paper's weighted-sum optima marked in every view,
and for the selected design (click a point) a TOML snippet in the format of
configs/stabilize.toml's [design_4p] table (or another config's table: `config_file`,
`config_table`), downloaded as a file, for `make stabilize`.

front.csv is read as a user would read it: `# ` lines are comments (shown on the page as
its provenance), then a header row, then one row per design; any column beyond the design
variables and the objectives is shown on hover and can colour the plot. plotly.js is
embedded (from the plotly package), so the page makes no network request.

`python -m pipeline.report.front_page results/pareto` rebuilds the page of a finished run (names of
the design variables and the objectives from its summary.json).
"""

from __future__ import annotations

import argparse
import json
import math
import re
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from ..files import write_bytes_atomic

#: units of this project's columns (shown on axes, in the hover and the filter labels)
UNITS: dict[str, str] = {
    "k_b": "N m/rad",
    "k_t": "N m/rad",
    "delta_b": "m",
    "delta_t": "m",
    "energy": "N² m² s",
    "mass": "kg",
    "m3": "kg",
    "m4": "kg",
    "Omega": "1/s²",
    "tau_peak": "N m",
}
#: a positive column spanning at least two decades (max / min) gets logarithmic axes
LOG_SPAN = 1e2
#: filter boxes offered, besides the objectives, when front.csv has the column
FILTERABLE = ("tau_peak",)
STABILIZE_TABLE = "design_4p"
STABILIZE_CONFIG = "configs/stabilize.toml"


class FrontPageError(ValueError):
    """front.csv or picks.json lacks what the page needs (a named column, a header)."""


def read_front_csv(path: Path) -> tuple[list[str], list[str], dict[str, list[Any]]]:
    """(comment lines without '# ', column names, values per column) of a front.csv.

    A column whose every cell parses as a float is a list of floats; any other column is
    kept as text."""
    comments: list[str] = []
    names: list[str] | None = None
    cells: list[list[str]] = []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if line.startswith("#"):
            comments.append(line[2:] if line.startswith("# ") else line[1:])
            continue
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(",")]
        if names is None:
            names = fields
            if len(set(names)) != len(names):
                raise FrontPageError(f"{path}: duplicate column names in the header {names}")
        elif len(fields) != len(names):
            raise FrontPageError(f"{path}, line {n}: {len(fields)} fields for {len(names)} columns")
        else:
            cells.append(fields)
    if names is None:
        raise FrontPageError(f"{path}: no header row")
    columns: dict[str, list[Any]] = {}
    for j, name in enumerate(names):
        raw = [r[j] for r in cells]
        try:
            columns[name] = [float(v) for v in raw]
        except ValueError:
            columns[name] = raw
    return comments, names, columns


def _flat_design(d: Mapping[str, Any]) -> dict[str, Any]:
    """A picks.json design ({"p": {...}, "accuracy": ..., ...}) as one column -> value map."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping) and k in ("p", "objectives"):
            out.update({kk: vv for kk, vv in v.items() if isinstance(vv, int | float)})
        elif isinstance(v, int | float) and not isinstance(v, bool):
            out[k] = v
    return out


def read_picks(path: Path | None) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(picks, reference designs) of a picks.json, each {"group", "label", "values"}.

    Picks are the knee points and the design nearest the pseudo-weights; reference designs
    are the feasible weighted-sum optima the study compared the front with."""
    if path is None or not path.is_file():
        return [], []
    data = json.loads(path.read_text())
    picks: list[dict[str, Any]] = []
    knees = data.get("knees") or []
    for i, knee in enumerate(knees, start=1):
        picks.append(
            {"group": "knee points", "label": f"knee point {i}", "values": _flat_design(knee)}
        )
    pw = data.get("pseudo_weights")
    if pw and pw.get("design"):
        w = ", ".join(f"{v:.2g}" for v in pw.get("requested", []))
        picks.append(
            {
                "group": f"pseudo-weights ({w})",
                "label": f"pseudo-weight pick ({w})",
                "values": _flat_design(pw["design"]),
            }
        )
    refs: list[dict[str, Any]] = []
    for name, ref in (data.get("reference_designs") or {}).items():
        if ref.get("feasible", True):
            refs.append(
                {
                    "group": "weighted-sum optima (paper)",
                    "label": f"weighted-sum {name} optimum",
                    "short": name,
                    "values": _flat_design(ref),
                }
            )
    return picks, refs


def _finite(values: Sequence[Any]) -> list[float]:
    return [v for v in values if isinstance(v, float) and math.isfinite(v)]


def _is_log(values: Sequence[Any]) -> bool:
    v = _finite(values)
    return bool(v) and min(v) > 0.0 and max(v) / min(v) >= LOG_SPAN


def _json_value(v: Any) -> Any:
    """JSON has no NaN or infinity: those go as the strings JavaScript's Number() reads."""
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    return v


def _find_row(
    values: Mapping[str, Any], columns: Mapping[str, list[Any]], names: Sequence[str]
) -> int | None:
    """The front.csv row with exactly these design variables, if any."""
    if not all(n in values for n in names):
        return None
    target = [values[n] for n in names]
    for i, row in enumerate(zip(*(columns[n] for n in names), strict=True)):
        if list(row) == target:
            return i
    return None


def page_data(
    front_csv: Path,
    picks_json: Path | None,
    *,
    objectives: Sequence[str],
    design_variables: Sequence[str],
    filterable: Sequence[str] = FILTERABLE,
    colour: str | None = None,
    units: Mapping[str, str] | None = None,
    config_table: str = STABILIZE_TABLE,
    config_file: str = STABILIZE_CONFIG,
    title: str | None = None,
) -> dict[str, Any]:
    """Everything the page shows, as plain data (embedded in the page as JSON)."""
    comments, names, columns = read_front_csv(front_csv)
    missing = [n for n in (*design_variables, *objectives) if n not in columns]
    if missing:
        raise FrontPageError(f"{front_csv} has no column {missing} (columns: {names})")
    if len(objectives) < 2:
        raise FrontPageError(f"the page needs at least two objectives, got {list(objectives)}")
    if any(isinstance(v, str) for n in (*design_variables, *objectives) for v in columns[n]):
        raise FrontPageError(f"{front_csv}: design variables and objectives must be numbers")
    unit = {**UNITS, **(units or {})}
    numeric = [n for n in names if all(isinstance(v, float) for v in columns[n])]
    filters = list(objectives) + [n for n in filterable if n in numeric and n not in objectives]
    if colour is None:
        colour = objectives[-1]
    if colour not in numeric:
        raise FrontPageError(f"cannot colour by {colour!r}: not a numeric column of {front_csv}")
    roles = {n: "design" for n in design_variables} | {n: "objective" for n in objectives}
    cols = []
    for n in names:
        fin = _finite(columns[n]) if n in numeric else []
        cols.append(
            {
                "name": n,
                "unit": unit.get(n, ""),
                "role": roles.get(n, "output"),
                "numeric": n in numeric,
                "log": n in numeric and _is_log(columns[n]),
                "min": min(fin) if fin else None,
                "max": max(fin) if fin else None,
            }
        )
    picks, refs = read_picks(picks_json)
    for p in picks:
        p["row"] = _find_row(p["values"], columns, design_variables)
    for r in refs:
        r["row"] = _find_row(r["values"], columns, design_variables)
    n_rows = len(columns[names[0]]) if names else 0
    return {
        "title": title or f"Pareto front: {n_rows} designs",
        "source": front_csv.name,
        "picks_source": picks_json.name if picks_json is not None else None,
        "provenance": comments,
        "n": n_rows,
        "columns": cols,
        "values": {n: [_json_value(v) for v in columns[n]] for n in names},
        "design_variables": list(design_variables),
        "objectives": list(objectives),
        "filterable": filters,
        "colour": colour,
        "picks": picks,
        "references": refs,
        "snippet": {
            "table": config_table,
            "config": config_file,
            "command": "make stabilize"
            + ("" if config_file == STABILIZE_CONFIG else f" CONFIG={config_file}"),
        },
    }


def _plotly_js() -> tuple[str, str]:
    """(plotly.min.js shipped with the plotly package, its version)."""
    from plotly.offline import get_plotlyjs

    js = get_plotlyjs()
    m = re.search(r"plotly\.js v(\d+\.\d+\.\d+)", js[:500])
    return js, m.group(1) if m else "unknown"


def _asset(name: str) -> str:
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def _script_json(obj: Any) -> str:
    """JSON safe inside <script>: no '</' can close the element."""
    text = json.dumps(obj, allow_nan=False, separators=(",", ":"), ensure_ascii=False)
    return text.replace("</", "<\\/").replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")


def render_front_page(data: Mapping[str, Any]) -> str:
    """The page's HTML: the template with the data, plotly.js and the page's script inlined."""
    plotly_js, version = _plotly_js()
    data = {**data, "plotly_version": version}
    parts = {
        "TITLE": _html_escape(str(data["title"])),
        "DATA": _script_json(data),
        "PLOTLY_JS": plotly_js,
        "PAGE_JS": _asset("front_page.js"),
    }
    template = _asset("front_page.html")
    # one pass, so a placeholder-like text inside a substituted part stays as it is
    return re.sub(r"@@(TITLE|DATA|PLOTLY_JS|PAGE_JS)@@", lambda m: parts[m.group(1)], template)


def _html_escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


def write_front_page(
    front_csv: Path,
    picks_json: Path | None,
    out_html: Path,
    *,
    objectives: Sequence[str],
    design_variables: Sequence[str],
    filterable: Sequence[str] = FILTERABLE,
    colour: str | None = None,
    units: Mapping[str, str] | None = None,
    config_table: str = STABILIZE_TABLE,
    config_file: str = STABILIZE_CONFIG,
    title: str | None = None,
) -> Path:
    """Write the page for `front_csv` (and `picks_json`, may be None) to `out_html`, atomically.

    `objectives`: the front's objectives (the first three are the 3-D view's axes; every
    pair is a projection); `design_variables`: the columns the config snippet sets;
    `filterable`: further columns with min/max boxes, where front.csv has them; `colour`:
    the column colouring the points at first (default: the last objective); `config_file`,
    `config_table`: the stabilize config and its design table the snippet replaces."""
    data = page_data(
        Path(front_csv),
        Path(picks_json) if picks_json is not None else None,
        objectives=objectives,
        design_variables=design_variables,
        filterable=filterable,
        colour=colour,
        units=units,
        config_table=config_table,
        config_file=config_file,
        title=title,
    )
    out_html = Path(out_html)
    write_bytes_atomic(out_html, render_front_page(data).encode("utf-8"))
    return out_html


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pipeline.report.front_page",
        description="Rebuild front.html of a finished Pareto run from its front.csv, "
        "picks.json and summary.json.",
    )
    parser.add_argument("folder", type=Path, help="the run's results folder, e.g. results/pareto")
    parser.add_argument("--out", type=Path, help="the page (default <folder>/front.html)")
    args = parser.parse_args(argv)
    summary = json.loads((args.folder / "summary.json").read_text())
    out = write_front_page(
        args.folder / "front.csv",
        args.folder / "picks.json",
        args.out or args.folder / "front.html",
        objectives=summary["objectives"],
        design_variables=summary["design_variables"],
    )
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
