"""The safeplan application: the command line, scenario files, episodes, reports and the demo.

These modules are built on the library (:mod:`safeplan`'s planner, estimator,
controller and simulation) and are not imported by it.

* :mod:`safeplan.app.cli` -- the ``safeplan`` command (``safeplan demo``,
  ``safeplan run SCENARIO.toml``).
* :mod:`safeplan.app.scenario` -- scenario files (TOML): :func:`load_scenario`,
  :func:`parse_scenario`, :func:`default_scenario`, :func:`demo_scenario` and the
  :class:`Scenario` they return.
* :mod:`safeplan.app.episodes` -- the main job: episodes of plan, drive, learn,
  re-plan, then a Monte Carlo evaluation (:func:`run_scenario`).
* :mod:`safeplan.app.report` -- the figures and ``report.md`` of a run.
* :mod:`safeplan.app.demo` -- the embedded demo scenario, run end to end.
"""
