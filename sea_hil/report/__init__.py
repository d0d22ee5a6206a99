"""Post-run reports and replay, from a run's MCAP log alone.

- ``summary``: the run summary from plain inputs, the one implementation behind ``run --json``
  and ``report --json``; ``Outcome``, the closing ``sea_hil.outcome`` metadata record.
- ``log``: ``load_run(path)`` → ``RunLog`` (config, outcome, per-cycle state and timing,
  events), truncated files included.
- ``report``: ``report_of(log)`` (the summary recomputed), ``compare(a, b)``.
- ``replay``: ``replay(log, overrides)``, the controller and guard rebuilt and fed the logged
  observations, checked bit for bit.
- ``plots``: ``plot_runs`` and ``plot_demo`` (matplotlib, headless; the optional extra
  ``sea-hil[plots]``); imported on use.
- ``demo``: ``write_demo_report``, the demo's Markdown table and figure next to its logs.

Errors: ``UsageError`` for a missing or unreadable file, ``ConfigError`` for a log without the
metadata a sea-hil run log has (both ``SeaHilError``, CLI exit 2).
"""
