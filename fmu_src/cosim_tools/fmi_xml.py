"""What pythonfmu 0.7.0 leaves out of an FMI 2.0 modelDescription.xml, for the project's FMUs.

Shared by ``build_fmu.py`` (HeadformImpactor.fmu) and ``bonnet_fmu/build.py``
(BonnetTarget.fmu). pythonfmu writes no units (upstream issue #33), no min/max on Real
variables, no ``ModelStructure/InitialUnknowns`` (fmpy's validation then fails) and overwrites the
capability flags it is not given; :func:`complete` adds them to the parsed document:

- a ``unit`` (and any other attribute: ``min``, ``max``...) on the typed element of the variables,
  every Real variable needing a unit;
- ``UnitDefinitions`` with the units used, from :data:`UNIT_DEFINITIONS` and the build's own;
- ``ModelStructure``: ``Outputs`` (with their dependencies when the build declares them) and
  ``InitialUnknowns`` (outputs and calculated parameters computed during initialization),
  ordered by variable index as FMI 2.0 requires;
- the CoSimulation capability flags;
- the elements in the order of the FMI 2.0 schema.

:func:`rewrite_member` then replaces the modelDescription.xml in the archive. Only the
standard library is used.
"""

from __future__ import annotations

import math
import os
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from xml.etree import ElementTree as ET

MODEL_DESCRIPTION = "modelDescription.xml"

UNIT_DEFINITIONS: dict[str, dict[str, float]] = {
    "1": {},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "deg": {"rad": 1, "factor": math.pi / 180.0},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Pa.s": {"kg": 1, "m": -1, "s": -1},
    "Pa/m": {"kg": 1, "m": -2, "s": -2},
    "Pa.s/m": {"kg": 1, "m": -2, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.s": {"kg": 1, "m": 1, "s": -1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
}
"""FMI 2.0 BaseUnit of every unit name the project's FMUs use: SI base-unit exponents and, for
units that are not coherent SI, the ``factor`` to SI. A build adds units that depend on its model
(the headform's "gn", scaled by its gravity constant) with ``extra_units``."""

_ORDER = (
    "ModelExchange",
    "CoSimulation",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
)
"""Children of fmiModelDescription in the order of the FMI 2.0 schema."""

_INITIAL_UNKNOWN = {"output", "calculatedParameter"}


def xml_value(value: object) -> str:
    """An attribute value as FMI 2.0 writes it (xs:boolean, xs:int, xs:double)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def complete(
    root: ET.Element,
    attributes: Mapping[str, Mapping[str, object]],
    *,
    capabilities: Mapping[str, bool] | None = None,
    extra_units: Mapping[str, Mapping[str, float]] | None = None,
    output_dependencies: Mapping[str, Sequence[str]] | None = None,
) -> ET.Element:
    """Return ``root`` (a parsed pythonfmu modelDescription) completed in place.

    ``attributes``: variable name -> attributes of its typed element (``unit``, ``min``...).
    ``capabilities``: CoSimulation flags. ``extra_units``: unit definitions added to
    :data:`UNIT_DEFINITIONS`. ``output_dependencies``: output name -> names of the variables it
    depends on directly (``()``: none, i.e. no direct feedthrough), for every output; None
    leaves the dependencies undeclared (any input may feed through). Raises ``ValueError``
    naming the variable or unit at fault.
    """
    variables = root.find("ModelVariables")
    if variables is None:
        raise ValueError(f"{MODEL_DESCRIPTION}: no ModelVariables element")
    scalars = variables.findall("ScalarVariable")
    names = [s.get("name", "") for s in scalars]
    unknown = sorted(set(attributes) - set(names))
    if unknown:
        raise ValueError(f"attributes given for variables that do not exist: {unknown}")

    definitions = {**UNIT_DEFINITIONS, **(extra_units or {})}
    used: set[str] = set()
    for scalar, name in zip(scalars, names, strict=True):
        typed = scalar[0]
        for key, value in attributes.get(name, {}).items():
            typed.set(key, xml_value(value))
        unit = typed.get("unit")
        if typed.tag == "Real" and unit is None:
            raise ValueError(f"{MODEL_DESCRIPTION}: Real variable {name!r} has no unit")
        if unit is not None:
            if unit not in definitions:
                raise ValueError(f"unit {unit!r} of variable {name!r} has no definition")
            used.add(unit)

    for old in root.findall("UnitDefinitions"):
        root.remove(old)
    units = ET.SubElement(root, "UnitDefinitions")
    for name in sorted(used):
        base = definitions[name]
        base = {k: xml_value(float(v) if k == "factor" else v) for k, v in base.items()}
        ET.SubElement(ET.SubElement(units, "Unit", name=name), "BaseUnit", base)

    if capabilities:
        cosim = root.find("CoSimulation")
        if cosim is None:
            raise ValueError(f"{MODEL_DESCRIPTION}: no CoSimulation element")
        for flag, value in capabilities.items():
            cosim.set(flag, xml_value(bool(value)))

    _model_structure(root, scalars, names, output_dependencies)

    children = list(root)
    for child in children:
        root.remove(child)
    for child in sorted(children, key=lambda e: _ORDER.index(e.tag) if e.tag in _ORDER else 99):
        root.append(child)
    return root


def _model_structure(
    root: ET.Element,
    scalars: list[ET.Element],
    names: list[str],
    output_dependencies: Mapping[str, Sequence[str]] | None,
) -> None:
    index = {name: i for i, name in enumerate(names, start=1)}
    outputs = [n for s, n in zip(scalars, names, strict=True) if s.get("causality") == "output"]
    if output_dependencies is not None and set(output_dependencies) != set(outputs):
        raise ValueError(
            f"output_dependencies must list every output: {sorted(outputs)}, "
            f"got {sorted(output_dependencies)}"
        )
    structure = root.find("ModelStructure")
    if structure is None:
        structure = ET.SubElement(root, "ModelStructure")
    for child in list(structure):
        structure.remove(child)
    if outputs:
        element = ET.SubElement(structure, "Outputs")
        for name in outputs:
            unknown = ET.SubElement(element, "Unknown", index=str(index[name]))
            if output_dependencies is not None:
                try:
                    deps = sorted(index[d] for d in output_dependencies[name])
                except KeyError as exc:
                    raise ValueError(f"output {name!r} depends on unknown {exc}") from None
                unknown.set("dependencies", " ".join(map(str, deps)))
    initial = [
        index[n]
        for s, n in zip(scalars, names, strict=True)
        if s.get("causality") in _INITIAL_UNKNOWN
        and s.get("initial") in (None, "approx", "calculated")
    ]
    if initial:
        element = ET.SubElement(structure, "InitialUnknowns")
        for i in initial:
            ET.SubElement(element, "Unknown", index=str(i))


def to_bytes(root: ET.Element) -> bytes:
    """The document as UTF-8 bytes, indented, with an XML declaration."""
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")


def rewrite_member(fmu: Path | str, member: str, data: bytes) -> None:
    """Replace ``member`` of the archive ``fmu`` by ``data`` (atomically: a temporary archive
    next to it is renamed into place)."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as src:
        if member not in src.namelist():
            raise ValueError(f"{fmu}: no {member} in the archive")
        handle, tmp_name = tempfile.mkstemp(suffix=".fmu", dir=fmu.parent)
        os.close(handle)
        try:
            with zipfile.ZipFile(tmp_name, "w", zipfile.ZIP_DEFLATED) as dst:
                for info in src.infolist():
                    content = data if info.filename == member else src.read(info.filename)
                    dst.writestr(info.filename, content, zipfile.ZIP_DEFLATED)
            os.replace(tmp_name, fmu)
        finally:
            if os.path.exists(tmp_name):
                os.unlink(tmp_name)


def complete_fmu(
    fmu: Path | str, attributes: Mapping[str, Mapping[str, object]], **kwargs: object
) -> None:
    """Complete the modelDescription.xml inside ``fmu`` in place (see :func:`complete`)."""
    with zipfile.ZipFile(fmu) as archive:
        root = ET.fromstring(archive.read(MODEL_DESCRIPTION))
    rewrite_member(fmu, MODEL_DESCRIPTION, to_bytes(complete(root, attributes, **kwargs)))
