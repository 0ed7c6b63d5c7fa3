"""Numba's cache of this package's kernels, kept consistent with all of their sources.

numba keys a cached kernel on its own source file only, while the compiled code of a kernel
includes the kernels it calls: the element kernel holds the laws' passes
(:mod:`headform.law_branch`, ...), the integrator's ``run_steps`` the element kernel and the
contact. After an edit of ``law_branch.py`` alone, the cached ``run_steps`` would still run the
old branch (measured: a tree's cache compiled before the last commits gave peak g differing in
the 14th digit from a fresh compilation of the same sources; an edit of a law's physics would
be silently ignored).

:func:`clear_stale_kernel_cache` keeps a digest of every source file of the package beside the
cache (``__pycache__/kernel_sources.sha256``). When the digest differs from the sources', it
deletes the package's numba cache files (``*.nbi``, ``*.nbc``) before any kernel is loaded, so
they are compiled afresh. A missing digest is written without deleting anything: a cache shipped
with an FMU comes without one and matches its sources by construction (the FMU's digest covers
them). Only the package's own ``__pycache__`` folder is checked: with ``NUMBA_CACHE_DIR`` set, or
a package folder that is not writable (numba then caches in a per-user folder), stale kernels
are the user's to delete.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
DIGEST_FILE = "kernel_sources.sha256"
CACHE_SUFFIXES = (".nbi", ".nbc")


def sources_digest(package_dir: Path) -> str:
    """SHA-256 over the names and bytes of the ``*.py`` files of ``package_dir`` (sorted)."""
    h = hashlib.sha256()
    for path in sorted(package_dir.glob("*.py")):
        h.update(path.name.encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def clear_stale_kernel_cache(package_dir: Path = PACKAGE_DIR) -> bool:
    """Delete the numba cache files of ``package_dir`` if its sources changed since the digest
    beside them was written; write the digest. Returns whether files were deleted. An
    unwritable folder is left as it is (no error)."""
    cache = package_dir / "__pycache__"
    stamp = cache / DIGEST_FILE
    digest = sources_digest(package_dir)
    try:
        previous = stamp.read_text(encoding="ascii").strip() if stamp.is_file() else None
        if previous == digest:
            return False
        cleared = False
        if previous is not None:
            for path in cache.iterdir():
                if path.suffix in CACHE_SUFFIXES:
                    path.unlink(missing_ok=True)
                    cleared = True
        cache.mkdir(exist_ok=True)
        tmp = cache / f"{DIGEST_FILE}.{digest[:8]}.tmp"
        tmp.write_text(digest + "\n", encoding="ascii")
        tmp.replace(stamp)
        return cleared
    except OSError:
        return False
