"""Import a script of ``examples/`` as a module, for the tests that run its functions."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def import_example(name: str) -> ModuleType:
    """The module ``examples/<name>.py`` (imported once, then reused)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # process pools pickle the example's functions by module name
    spec.loader.exec_module(module)
    return module
