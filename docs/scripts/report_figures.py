"""Draw the report picture sets of the quick-start and the 24 h creep protocol into docs/figures, and the
quick-start's set again at one journal column's width without titles, as a paper takes them.

    python docs/scripts/report_figures.py
"""

from pathlib import Path

import triaxlab
from triaxlab.plot import PictureOptions, plot_result

ROOT = Path(__file__).resolve().parents[2]

for name in ("quickstart", "creep_24h"):
    result = triaxlab.run(ROOT / "protocols" / f"{name}.yaml")
    for path in plot_result(result, ROOT / "docs" / "figures" / f"report_{name}", overwrite=True):
        print(path)
    if name == "quickstart":
        column = PictureOptions(width=85 / 25.4, title=False)
        for path in plot_result(result, ROOT / "docs" / "figures" / f"report_{name}_85mm", overwrite=True, options=column):
            print(path)
