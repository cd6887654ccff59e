"""The built-in emotion-component estimators, one package each.

Every estimator package has the same shape: ``plugin.py`` is its only glue (its parameters,
its :class:`~usdemo.records.EstimatorSpec` and the ``usdemo_estimators`` hook), the other
modules are its algorithm. Estimators build on :mod:`usdemo.motion` (the maths they share with
the metrics) and never import one another or :mod:`usdemo.metrics` (an import-linter contract
in pyproject.toml keeps it so).

- :mod:`.variance_bbox`      the paper (Higashi et al.), the default
- :mod:`.posture_amplitude`  beyond the paper: mean posture and deviation amplitude
- :mod:`.relation_aware`     beyond the paper: every part of the component carried as far as the
                             target's action is related to the neutral's (the recommended built-in)
"""
