"""The loop's settings."""

from __future__ import annotations

from dataclasses import dataclass

from headform.params import MODEL_V2_SKIN, HeadformParams, InvalidParameterError
from headform_lab.effects import LIBRARY_NAMES, effect
from headform_lab.identification import DEFAULT_LAW, LAWS
from headform_lab.loop.simulation import available_workers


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
    ``workers``: processes that run the simulations the loop knows in advance (a model effect's
    design points, a verification round's tests; :func:`~headform_lab.loop.simulation.prefetch`);
    None: one per processor, 1: every drop in this process. The result does not depend on it.
    ``base_law``: the skin law of the base model (:data:`~headform_lab.identification.LAWS`);
    the loop does not try it as an effect (:data:`~headform_lab.effects.LAW_EFFECTS`).
    :meth:`for_base_law` sets it together with its stored calibration.
    """

    effects: tuple[str, ...] = LIBRARY_NAMES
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
    workers: int | None = None
    base_law: str = DEFAULT_LAW

    @classmethod
    def for_base_law(cls, name: str, **settings: object) -> LoopConfig:
        """A configuration whose base model has the skin law ``name`` with its stored
        calibration (:data:`BASE_LAW_CALIBRATIONS`), whose claims must beat a recalibration of
        it unless ``settings`` say otherwise; InvalidParameterError naming 'base_law' for a law
        without one."""
        if name not in BASE_LAW_CALIBRATIONS:
            raise InvalidParameterError(
                "base_law", name, f"a law with a stored calibration: {list(BASE_LAW_CALIBRATIONS)}"
            )
        settings.setdefault("recalibrate", True)
        return cls(base_law=name, base_params=BASE_LAW_CALIBRATIONS[name], **settings).validate()

    @property
    def n_workers(self) -> int:
        """The number of simulation processes (``workers``, or one per processor)."""
        return available_workers() if self.workers is None else self.workers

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
        if self.base_law not in LAWS:
            raise InvalidParameterError("base_law", self.base_law, f"one of {list(LAWS)}")
        if self.workers is not None and not (isinstance(self.workers, int) and self.workers >= 1):
            raise InvalidParameterError("workers", self.workers, "None or an integer >= 1")
        if self.refine_rounds < 0:
            raise InvalidParameterError("refine_rounds", self.refine_rounds, ">= 0")
        for name in ("claim_threshold", "ambiguity_margin", "shift_window_s"):
            if not getattr(self, name) > 0.0:
                raise InvalidParameterError(name, getattr(self, name), "> 0")
        return self


BASE_LAW_CALIBRATIONS: dict[str, tuple[tuple[str, float], ...]] = {
    DEFAULT_LAW: (),
    "mooney_rivlin_prony": tuple(MODEL_V2_SKIN.items()),
}
"""The base models a loop can start from, by skin law: the preset's (model version 3, the
default law identified on seed Table 5 with its ground plate) and the seed's law, one linear
Prony branch calibrated on the 376 mm drop alone (model version 2's skin)."""
