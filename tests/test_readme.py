"""The README and its pages under docs/ state the FMU interface as the build defines it (names
are the interface), and their relative links point to files of the repository."""

from __future__ import annotations

import itertools
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def _interface_rows() -> list[str]:
    table = subprocess.run(
        [sys.executable, str(REPO / "build_fmu.py"), "--interface-markdown"],
        capture_output=True, text=True, check=True, cwd=REPO,
    ).stdout.strip()  # fmt: skip
    rows = table.splitlines()
    assert len(rows) > 40
    return rows


def _expand_braces(name: str) -> list[str]:
    """`cg_{x,y,z}_m` -> cg_x_m, cg_y_m, cg_z_m (every brace group, as the README writes them)."""
    parts = re.split(r"\{([^}]*)\}", name)
    choices = [[p] if i % 2 == 0 else p.split(",") for i, p in enumerate(parts)]
    return ["".join(c) for c in itertools.product(*choices)]


def test_fmu_page_interface_table_is_the_built_one() -> None:
    page = (REPO / "docs" / "fmu.md").read_text()
    missing = [row for row in _interface_rows() if row not in page]
    assert not missing, (
        "docs/fmu.md interface table is stale (python build_fmu.py --interface-markdown):\n"
        + "\n".join(missing)
    )


def test_readme_variable_summary_names_every_variable() -> None:
    names = [row.split("|")[1].strip().strip("`") for row in _interface_rows()[2:]]
    section = (REPO / "README.md").read_text().split("## Driving the FMU", 1)[1].split("\n## ")[0]
    summary = re.sub(r"```.*?```", "", section, flags=re.DOTALL)
    listed = {n for code in re.findall(r"`([^`]+)`", summary) for n in _expand_braces(code)}
    missing = [name for name in names if name not in listed]
    assert not missing, f"README's variable summary misses {missing}"


def test_relative_links_point_to_files() -> None:
    broken = []
    for page in PAGES:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            if not (page.parent / target.split("#")[0]).exists():
                broken.append(f"{page.relative_to(REPO)}: {target}")
    assert not broken, "broken relative links:\n" + "\n".join(broken)
