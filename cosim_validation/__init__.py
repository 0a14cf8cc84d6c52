"""The validation scripts of cosim: each module computes the figures that docs/validation.md
quotes, against a named reference (exact solution, experiment or finer computation).

Run one with ``python -m cosim_validation.<module> [ARGS]`` or through the index,
``python -m cosim.validate NAME [ARGS]``; ``python -m cosim.validate --report [--quick]``
runs the registered checks and writes docs/report.md. The modules read the case files and
reference data of a source checkout (``CASES``), so install it editable
(``python -m pip install -e .``).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


def run_file(data: dict, output: Path, source: str = "validation") -> Path:
    """Run a case given as a dict through :class:`cosim.run.Runner` into the run file
    ``output`` (no checkpoints); return its path."""
    import copy

    from cosim.case import case_from_dict
    from cosim.run import Runner

    data = copy.deepcopy(data)
    data.setdefault("checkpoint", {})["interval"] = 0.0
    return Runner(case_from_dict(data, source), output, keep_last_good=False).run().output


def run_case(data: dict, source: str = "validation"):
    """Run a case given as a dict (a case file read with ``tomllib``, perhaps changed) through
    :class:`cosim.run.Runner` into a temporary run file, without checkpoints; return the
    coupling at the end of the run (its solvers hold the final state)."""
    import copy
    import tempfile

    from cosim.case import case_from_dict
    from cosim.run import Runner

    data = copy.deepcopy(data)
    data.setdefault("checkpoint", {})["interval"] = 0.0
    case = case_from_dict(data, source)
    with tempfile.TemporaryDirectory() as tmp:
        runner = Runner(case, Path(tmp) / "run.h5", keep_last_good=False)
        runner.run()
    return runner.coupling


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend (imported only when a plot is drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
