"""The parts of ``tools/bench.py``: one module per figure family (see its docstring)."""
