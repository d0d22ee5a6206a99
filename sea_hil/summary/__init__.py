"""What a run amounts to, from plain inputs (no I/O): the run summary (``run.py``), loop
timing statistics (``timing.py``) and bus statistics (``bus.py``). Shared by ``runtime/``,
which produces them during a run, and ``report/``, which recomputes them from a log."""
