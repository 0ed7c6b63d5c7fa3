"""A second independent generator: the FE skin with another law on the converged mesh.

The sphere generator (:mod:`headform_lab.independent`) is of another model form altogether, but
a rigid sphere on a lumped contact has no mechanism for some of the library's effects (friction
does nothing in its vertical drops: the contact point does not slip). This generator keeps the
FE headform, so every effect acts through the same physics as in the loop's model, and changes
what the loop's base model cannot refit:

- the mesh: the converged 28 x 4 skin (``MESHES["converged"]``, 9408 hexahedra) instead of the
  loop's default 14 x 2 (they differ by up to 5.8 % in peak, docs/mesh_convergence);
- the skin law: the seed's bulk modulus (1e8 Pa, the CalculiX deck's, instead of 1.5e8) and
  model version 2's linear Prony branch (:data:`~headform.params.MODEL_V2_SKIN`: G1 1.89e7 Pa,
  tau 0.37 ms, no power-law flow) instead of version 3's power-law branch. The loop's reference
  calibration refits G1, tau and the flow exponent, not the bulk modulus or the mesh, and the two
  branches' rate dependence differs (version 2 stiffens too fast with speed: +17.6 % peak at
  880 mm where version 3 is within 5 %).

An effect is applied exactly as the loop applies it to the solver
(:meth:`headform_lab.effects.Effect.apply_model`), then translated onto this law: each of the
viscoelastic branch's constants is the other law's times the effect's factor on the preset's
(the flow exponent: plus its change); everything else passes through.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from headform.params import MESHES, MODEL_V2_SKIN, DropConditions, HeadformParams
from headform.solver import simulate_drop
from headform_lab.independent import STANDARD_TESTS
from headform_lab.records import MeasuredTest
from headform_lab.synthetic import HIDDEN_EFFECTS, SyntheticTest, recorded_dataset

OTHER_BULK_MODULUS_PA = 1.0e8
OTHER_SKIN: dict[str, float] = {**MODEL_V2_SKIN, "skin_bulk_modulus_pa": OTHER_BULK_MODULUS_PA}
"""The generator's skin constants where they differ from the preset's."""


def other_law_params(params: HeadformParams, nominal: HeadformParams) -> HeadformParams:
    """``params`` (the preset ``nominal`` with an effect applied) on this generator's law and
    mesh: the effect's factor on each constant of :data:`OTHER_SKIN` carried over (the flow
    exponent's change added)."""
    changes: dict[str, float | int] = dict(MESHES["converged"])
    for name, value in OTHER_SKIN.items():
        if name == "skin_flow_exponent":
            changes[name] = value + params.skin_flow_exponent - nominal.skin_flow_exponent
        else:
            changes[name] = value * getattr(params, name) / getattr(nominal, name)
    return replace(params, **changes).validate()


@lru_cache(maxsize=256)
def _drop(params: HeadformParams, conditions: DropConditions) -> tuple[np.ndarray, np.ndarray]:
    result = simulate_drop(params, conditions)
    return result.time_s, result.accel_body_g


def other_law_dataset(
    hidden: str | None,
    values: dict[str, float | str] | None = None,
    *,
    tests: tuple[SyntheticTest, ...] = STANDARD_TESTS,
    **options: object,
) -> list[MeasuredTest]:
    """The tests of one data set of this generator with the effect ``hidden`` (None: noise
    only); ``values`` default to :data:`~headform_lab.synthetic.HIDDEN_EFFECTS` [hidden]; the
    ``options`` (noise, sample rate, filter, pre-trigger, record length, seed) and the record
    layout are those of :func:`headform_lab.synthetic.recorded_dataset`. Each drop costs about
    15 times a default-mesh drop (1-2 s); drops are cached."""

    def drop(
        params: HeadformParams, nominal: HeadformParams, conditions: DropConditions
    ) -> tuple[np.ndarray, np.ndarray]:
        return _drop(other_law_params(params, nominal), conditions)

    return recorded_dataset(hidden, values, HIDDEN_EFFECTS, drop, tests=tests, **options)
