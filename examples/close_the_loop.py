"""Close the loop on a synthetic data set with an undeclared effect, then on the seed's Table 5.

``python examples/close_the_loop.py [OUT_DIR]`` writes a five-test synthetic data set whose
drops sit on a compliant support nobody declared, runs the measured-data loop on it (report in
``OUT_DIR/report``), and runs the loop on the seed's Table 5 laboratory drops (report in
``OUT_DIR/table5``). The same as ``headform loop DATA_DIR --out REPORT_DIR``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from headform_lab.loop.config import LoopConfig
from headform_lab.synthetic import write_synthetic_dataset
from headform_tools.loop_report import run_and_report

TABLE5 = Path(__file__).resolve().parent / "data" / "seed_table5"


def close_the_loop(
    out_dir: Path | str,
    hidden: str = "support_compliance",
    *,
    show_plot: bool = False,
    effects: tuple[str, ...] | None = None,
    seed: int = 0,
) -> dict:
    """Generate the data set with ``hidden`` in ``out_dir/data``, run the loop, write the report
    to ``out_dir/report`` and return it; ``show_plot`` opens the measured-vs-model figure."""
    out = Path(out_dir)
    write_synthetic_dataset(out / "data", hidden, seed=seed)
    result = run_and_report(out / "data", out / "report", effects=effects or LoopConfig().effects)
    if show_plot:
        import matplotlib.image as mpimg
        import matplotlib.pyplot as plt

        plt.imshow(mpimg.imread(out / "report" / "overlay.png"))
        plt.axis("off")
        plt.show()
    return result.report


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="loop_"))
    close_the_loop(target, show_plot=False)
    run_and_report(TABLE5, target / "table5")
