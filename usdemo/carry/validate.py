"""``usdemo learn --validate leave-one-style-out``: does the carry layer generalise to an emotion
the library never saw?

Every evaluation case (``--cases``, the files of ``usdemo evaluate``) is run through the
relation-aware estimator three ways:

  ``relation-aware``                 no carry layer
  ``relation-aware+carry-loso``      a layer fitted without the case's style: every library
                                     style whose label is the case's ``style`` (in any session)
                                     is left out, its takes too; the neutral takes stay (they
                                     are what a studio labels once)
  ``relation-aware+carry-library``   the layer fitted on the whole library: the emotional takes
                                     of the case (E, and G's takes) are in it, so this is the
                                     in-library number, not a measurement of generalisation

and the report is the evaluation's (median share of the gap closed per relation, split, group).
The library is read and measured once; each left-out fit is a few einsums.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..clip import Clip
from .learn import Measured, fit_model
from .model import CarryModel
from .transfer import ESTIMATOR, transfer

LOSO = f"{ESTIMATOR}+carry-loso"
IN_LIBRARY = f"{ESTIMATOR}+carry-library"
SCHEMES = ("leave-one-style-out",)


def left_out_for(measured: Measured, style: str) -> list[str]:
    """The library style keys with the label ``style`` (``session/style`` or ``style``)."""
    return [k for k in measured.by_style if k.rsplit("/", 1)[-1] == style]


def carry_method(model: CarryModel, params: Mapping[str, Any], intensity: float
                 ) -> Callable[[Clip, Clip, Clip], Clip]:
    def run(b: Clip, e: Clip, t: Clip) -> Clip:
        out, _, _ = transfer(b, e, t, model, params=params, intensity=intensity)
        return out
    return run


def extra_methods(measured: Measured, params: Mapping[str, float] | None = None,
                  in_library: bool = True):
    """The evaluation runner's ``extra`` hook: per case, the LOSO method (and the in-library one)."""
    full = fit_model(measured, params=params) if in_library else None
    per_style: dict[str, CarryModel] = {}

    def extra(case) -> list[tuple[str, Callable[[Clip, Clip, Clip], Clip]]]:
        if case.style not in per_style:
            per_style[case.style] = fit_model(measured, params=params, leave_out=left_out_for(measured, case.style))
        est_params = dict(case.params.get(ESTIMATOR, {}))
        out = [(LOSO, carry_method(per_style[case.style], est_params, case.intensity))]
        if full is not None:
            out.append((IN_LIBRARY, carry_method(full, est_params, case.intensity)))
        return out
    return extra, [LOSO] + ([IN_LIBRARY] if in_library else [])


def run_validation(measured: Measured, cases: Sequence[Any], out_dir: Path, *, params=None, force: bool = False,
                   dtw: bool = False, plots: bool = False, command: str = "", case_files: str = "",
                   progress=None):
    """Run the cases (module docstring) and write the evaluation report to ``out_dir``; the run."""
    from ..evaluate import report, runner

    extra, names = extra_methods(measured, params)
    run = runner.run_cases(cases, [ESTIMATOR], dtw=dtw, progress=progress, extra=extra, extra_names=names)
    report.write_report(run, out_dir, force=force, plots=plots, command=command, case_file=case_files)
    return run
