"""The loop's settings."""

from __future__ import annotations

from dataclasses import dataclass

from headform.params import HeadformParams, InvalidParameterError
from headform_lab.effects import EFFECT_NAMES, effect


@dataclass(frozen=True)
class LoopConfig:
    """Settings of the loop.

    ``verify_top``: model effects whose surrogate fit ranks among the best this many candidates
    are simulated at their fitted point (None: every model effect). ``refine_rounds``: surrogate
    corrections after the first verification. ``loo_top``: the leave-one-test-out check runs for
    this many of the significant candidates with the best dBIC (and for every rival within the
    ambiguity margin of the best). ``base_params``: (field, value) pairs of
    :class:`~headform.params.HeadformParams` that replace the preset's in every test's base model
    (a recalibrated base, :mod:`headform_lab.reference`); empty: the preset. ``recalibrate``:
    fit the recalibration candidate (:data:`~headform_lab.effects.RECALIBRATION`) that every
    other claim must beat (None: when ``base_params`` is empty, i.e. without a reference
    series). ``joint``: also fit the declared pairs of effects
    (:data:`~headform_lab.effects.JOINT_EFFECTS`) whose two effects are in ``effects``.
    """

    effects: tuple[str, ...] = EFFECT_NAMES
    verify_top: int | None = None
    refine_rounds: int = 2
    claim_threshold: float = 10.0
    ambiguity_margin: float = 10.0
    shift_window_s: float = 5.0e-4
    loo_top: int = 3
    max_nfev: int = 200
    base_params: tuple[tuple[str, float], ...] = ()
    recalibrate: bool | None = None
    joint: bool = True

    @property
    def recalibrates(self) -> bool:
        """Whether the loop fits the recalibration candidate."""
        return not self.base_params if self.recalibrate is None else self.recalibrate

    def validate(self) -> LoopConfig:
        for name in self.effects:
            effect(name)
        fields = set(HeadformParams.__dataclass_fields__)
        for item in self.base_params:
            if len(item) != 2 or item[0] not in fields or item[0] == "headform":
                raise InvalidParameterError(
                    "base_params", item, "(name, value) pairs of HeadformParams fields"
                )
        if self.verify_top is not None and self.verify_top < 0:
            raise InvalidParameterError("verify_top", self.verify_top, "None or >= 0")
        if self.refine_rounds < 0:
            raise InvalidParameterError("refine_rounds", self.refine_rounds, ">= 0")
        for name in ("claim_threshold", "ambiguity_margin", "shift_window_s"):
            if not getattr(self, name) > 0.0:
                raise InvalidParameterError(name, getattr(self, name), "> 0")
        return self
