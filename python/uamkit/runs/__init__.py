"""The engine layer under every Python front end (``study``, ``sweep``, ``tune``,
``claims``, ``reproduce`` and the API's :func:`uamkit.run_batch`).

- :mod:`~uamkit.runs.overrides`: the override encoder (Python values and sampled values
  to the one override rule, ``Scenario.with_overrides``);
- :mod:`~uamkit.runs.batch`: a batch of scenarios run natively (the only caller of the
  core's ``run_batch``): summaries with failures as rows, or full logs;
- :mod:`~uamkit.runs.sampling`: the distributions of a varied field and the sample draws;
- :mod:`~uamkit.runs.metrics`: the metrics of a run as named table columns;
- :mod:`~uamkit.runs.backends`: where chunks of runs execute (``local`` or ``dask``).

The engine imports the core (``uamkit._core``), :mod:`uamkit.errors`,
:mod:`uamkit.result` and :mod:`uamkit.limits`, never a front end (docs/architecture.md).
"""
