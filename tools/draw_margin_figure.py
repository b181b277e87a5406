"""docs/pareto_margin.png: the default Pareto front (results/pareto/front.csv, `make pareto`)
coloured by alpha_margin, and tau_peak against alpha_margin (docs/pareto.md sec. 2).

    python tools/draw_margin_figure.py [FRONT_CSV]
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.paths import RESULTS  # noqa: E402
from pipeline.report.plots_pareto import margin_figure  # noqa: E402


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else RESULTS / "pareto" / "front.csv"
    front = pd.read_csv(path, comment="#")
    files = margin_figure(
        ROOT / "docs" / "pareto_margin",
        *(front[c].to_numpy() for c in ("accuracy", "energy", "tau_peak", "alpha_margin")),
    )
    for f in files:
        if f.suffix == ".pdf":
            f.unlink()  # the documentation shows the PNG
        else:
            print("wrote", f)


if __name__ == "__main__":
    main()
