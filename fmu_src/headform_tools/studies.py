"""Output of the example studies: their results as JSON, a Markdown table, a figure."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path


def write_study(
    out_dir: Path,
    study: dict[str, object],
    markdown: Callable[[dict[str, object]], str],
    plot: Callable[[dict[str, object], Path], None] | None = None,
    show_plot: bool = False,
) -> None:
    """Write ``study.json``, ``study.md`` (``markdown(study)``) and, with ``plot``, ``errors.png``
    (``plot(study, path)``) to ``out_dir``; show the figure when ``show_plot``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "study.json").write_text(json.dumps(study, indent=2) + "\n")
    (out / "study.md").write_text(markdown(study))
    if plot is None:
        return
    plot(study, out / "errors.png")
    if show_plot:
        import matplotlib.image as mpimg
        import matplotlib.pyplot as plt

        plt.imshow(mpimg.imread(out / "errors.png"))
        plt.axis("off")
        plt.show()
