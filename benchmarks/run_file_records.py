"""Cost of a run file record in the run's process: written there, or handed to the writer child.

The records of the ODE test case (two solvers, 1- and 2-point snapshots, series, two
exchanges), 200 of them, one per step, with a step of ``--step`` ms of wall time between
(a sleep). Prints, for each way of writing: the wall time of a step and its record, the time
spent in ``record()``, and the CPU time of the run's process per record.

Run: ``python benchmarks/run_file_records.py --step 20``
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.io.writer import RunWriter


def record(w: RunWriter, t: float) -> None:
    w.record(t, {"a": {"snapshot": {"points": np.zeros((1, 2)), "x": np.ones(1)},
                       "series": {"x": np.array([t]), "norm": 1.0}},
                 "b": {"snapshot": {"points": np.zeros((2, 2)), "x": np.ones(2)},
                       "series": {"x": np.array([t, t]), "norm": 1.0}}},
             {"a.link->b.link": {"points": np.zeros((1, 2)), "fields": {"x": np.ones(1)},
                                 "diagnostics": {}},
              "b.link->a.link": {"points": np.zeros((2, 2)), "fields": {"x": np.ones(2)},
                                 "diagnostics": {}}})


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--step", type=float, default=20.0, help="wall time of a step, ms")
    p.add_argument("--records", type=int, default=200)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for process in (False, True):
            w = RunWriter(Path(tmp) / f"run_{process}.h5", "", {"a": 0, "b": 0}, "now",
                          process=process)
            start, cpu, inside = time.perf_counter(), time.process_time(), 0.0
            for k in range(args.records):
                t = 0.01 * k
                w.record_step(t, 1, 0.0)
                t0 = time.perf_counter()
                record(w, t)
                inside += time.perf_counter() - t0
                time.sleep(args.step / 1e3)
            w.set_status("finished")
            w.close()
            n = args.records
            print(f"{'writer child' if process else 'in-process  '}: step + record "
                  f"{1e3 * (time.perf_counter() - start) / n:5.1f} ms, in record() "
                  f"{1e3 * inside / n:5.1f} ms, CPU of the run's process per record "
                  f"{1e3 * (time.process_time() - cpu) / n:5.1f} ms")


if __name__ == "__main__":
    main()
