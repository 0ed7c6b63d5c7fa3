"""The measured-data loop: residual -> missing effect -> add it -> error before and after.

Given a data set (a folder of measured drop tests, :mod:`headform_lab.measured`, or a scalar data
set of peak/HIC results, :func:`~headform_lab.loop.dataset.read_scalar_dataset`),
:func:`~headform_lab.loop.driver.run_loop`

1. simulates every test at its declared conditions with the current model and passes the result
   through the measurement chain of :mod:`headform_lab.effects` (anti-alias, sampling on the test's
   own sample instants, the declared CFC filter); an unfiltered record is CFC 1000-filtered on
   both sides. Time is aligned by contact onset, then refined: every fit below carries one time
   shift per test as a nuisance parameter (within +-0.5 ms of the onset alignment);
2. computes the residual and the errors per test and for the set (peak, HIC15, HIC36 in %, the
   NRMSE of the resultant over the pulse, the ISO/TS 18571 rating, :mod:`headform_lab.rating`,
   the velocity change over the pulse) and
   the noise floor from the record's quiet segment (pre-trigger, else the free flight after
   the rebound, else the tail: :func:`headform_lab.measured.record_noise_floor`; per axis,
   pooled over the tests of one sample rate and filter), plus the
   diagnostic signatures (delta-v against the model's, residual scaling with impact speed,
   residual spectrum, lateral channels, pre-trigger level, tail after the pulse)
   (:mod:`~headform_lab.loop.dataset`, :mod:`~headform_lab.loop.errors`);
3. fits every effect of the library over the whole series and ranks them. The statistic is the
   noise-weighted chi-square of all samples and axes, chi2 = rho sum ((model - measured) /
   sigma_axis)^2, where rho = n_eff / n is the white-noise bandwidth fraction of the declared
   filter (the record's samples are correlated by the filter; for residuals within the
   filter's pass band rho chi2 is the exact Gaussian log-likelihood ratio). With
   c = max(1, min chi2 / (n_eff - k)) (quasi-likelihood overdispersion: what no candidate
   explains inflates the noise), the score of an effect is its BIC gain over the current model,
   dBIC = (chi2_effect - chi2_none) / c + k ln n_eff, and its leave-one-test-out gain is
   dLOO = (sum_i chi2_i(fitted without test i) - chi2_none) / c. An effect is claimed when both
   are below -10 (strong evidence). A claim whose fitted parameter ended at a bound of its range
   is not a clean claim: it ranks below every claim inside its range (``effects_ranked`` lists
   the claims inside their range by score, then those at a bound, then the rest by dBIC), and
   when it is the one chosen, ``effect_at_bound`` names its parameters at the bound (the data
   ask for more than the range allows: another cause, or a range to widen). The score of a
   claim is the weaker of its dBIC and dLOO: under a model-form mismatch the in-sample fit
   rewards the effect that best absorbs the model's misfit on these tests, the prediction of a
   left-out test the effect whose pattern across the tests holds (a drop-height error of
   another model form: dBIC prefers a gain by 72, dLOO the drop height; scored by the weaker,
   the height wins by 53). When another effect with dBIC below -10 comes within 10 of the
   chosen claim's score (or beats it), the result is "ambiguous" (and no effect is added); when
   nothing is claimable, "none" (the fits:
   :mod:`~headform_lab.loop.fitting`; the scores and the decision:
   :mod:`~headform_lab.loop.selection`). Without a reference series (empty ``base_params``)
   the loop also fits the recalibration candidate
   (:data:`~headform_lab.effects.RECALIBRATION`, the base model's skin G1 and tau within
   physical bounds), and an effect is claimable only with a dBIC at least the claim threshold
   below the recalibration's (``skin_viscoelasticity``, which changes only those constants, is
   exempt). The declared pairs (:data:`~headform_lab.effects.JOINT_EFFECTS`) are fitted as
   ``A+B`` and named together (``claimed_effects``) when a pair beats each of its effects alone
   and the best single claim by the threshold. With more than one declared set-up, each set-up
   effect is also fitted on each set-up alone (``NAME@SETUP``);
4. the chosen effect is added (model effects: the fitted solver inputs, which are real solver
   parameters; measurement effects: the corrected measurement chain) and the errors are
   reported before and after (:mod:`~headform_lab.loop.report`).

Model effects are fitted on a quadratic surrogate, verified and corrected by real simulations
(:mod:`~headform_lab.loop.fitting`); every reported score and error of a verified effect comes
from real simulations. Simulations are cached by their inputs (frozen parameter dataclasses),
so the design points are shared between data sets.

Modules: :mod:`~headform_lab.loop.config` (the settings), :mod:`~headform_lab.loop.simulation`
(the cached simulations), :mod:`~headform_lab.loop.dataset`, :mod:`~headform_lab.loop.fitting`,
:mod:`~headform_lab.loop.selection`, :mod:`~headform_lab.loop.errors`,
:mod:`~headform_lab.loop.report` and :mod:`~headform_lab.loop.driver` (:func:`run_loop`,
:func:`run_folder`, :func:`base_fit`).
"""
