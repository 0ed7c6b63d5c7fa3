"""Tests of the numba cache guard (headform.kernel_cache): the package's cached kernels are
deleted when any of its sources changes, kept otherwise."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from headform.kernel_cache import DIGEST_FILE, clear_stale_kernel_cache, sources_digest


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "pkg"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "element.py").write_text("A = 1\n")
    (pkg / "law_branch.py").write_text("B = 2\n")
    for name in ("element.element_forces-1.py311.nbi", "element.element_forces-1.py311.1.nbc"):
        (pkg / "__pycache__" / name).write_bytes(b"cache")
    (pkg / "__pycache__" / "element.cpython-311.pyc").write_bytes(b"bytecode")
    return pkg


def _cached(pkg: Path) -> list[str]:
    return sorted(p.name for p in (pkg / "__pycache__").iterdir() if p.suffix in (".nbi", ".nbc"))


def test_a_cache_without_a_digest_is_kept_and_the_digest_written(tmp_path: Path) -> None:
    """An FMU's shipped cache comes without the digest: kept."""
    pkg = _package(tmp_path)
    assert clear_stale_kernel_cache(pkg) is False
    assert len(_cached(pkg)) == 2
    stamp = (pkg / "__pycache__" / DIGEST_FILE).read_text().strip()
    assert stamp == sources_digest(pkg)


def test_the_cache_is_kept_while_the_sources_are_unchanged(tmp_path: Path) -> None:
    pkg = _package(tmp_path)
    clear_stale_kernel_cache(pkg)
    os.utime(pkg / "element.py", (1.0, 1.0))  # a new modification time, the same bytes
    assert clear_stale_kernel_cache(pkg) is False
    assert len(_cached(pkg)) == 2


@pytest.mark.parametrize("edited", ["element.py", "law_branch.py", "law_new.py"])
def test_an_edit_of_any_source_deletes_every_cached_kernel(tmp_path: Path, edited: str) -> None:
    """The caller's cache holds its callees' code: an edit of a callee's file (or a new module)
    must clear the caller's kernels too; the bytecode cache is not numba's and stays."""
    pkg = _package(tmp_path)
    clear_stale_kernel_cache(pkg)
    (pkg / edited).write_text("B = 3\n")
    assert clear_stale_kernel_cache(pkg) is True
    assert _cached(pkg) == []
    assert (pkg / "__pycache__" / "element.cpython-311.pyc").is_file()
    assert (pkg / "__pycache__" / DIGEST_FILE).read_text().strip() == sources_digest(pkg)
    assert clear_stale_kernel_cache(pkg) is False


def test_an_unwritable_cache_folder_is_no_error(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "element.py").write_text("A = 1\n")
    (pkg / "__pycache__").write_text("a file where the folder would be")
    assert clear_stale_kernel_cache(pkg) is False
