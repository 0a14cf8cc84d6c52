"""Two MPI ranks: the same numbers as one process, and a clean end when a rank fails.

These tests start `mpirun -n 2 cosim run ...` themselves (mpich from PyPI provides mpirun).
"""

import os
import signal
import subprocess
import time

import pytest

from cosim.io import read_checkpoint, read_snapshots
from cosim.io.hdf5 import read_status
from tests.conftest import ODE_MATRIX, cosim_cmd, mpirun, ode_case, run_cosim
from tests.unit.test_run_output import assert_same_run_files, wait_for_status

pytestmark = pytest.mark.mpi

MPIRUN = mpirun()
if MPIRUN is None:
    if os.environ.get("CI"):
        raise RuntimeError("mpirun not found: the test extra must install mpich")
    pytest.skip("mpirun not found", allow_module_level=True)


def mpi_cosim(*args, timeout=120):
    return subprocess.run([MPIRUN, "-n", "2", *cosim_cmd(), *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize("scheme", ["serial", "parallel", "implicit"])
def test_two_ranks_give_the_serial_output_bit_for_bit(write_case, tmp_path, scheme):
    case = write_case(ode_case(t_end=0.5, interval=0.05, scheme=scheme))
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    r1 = run_cosim("run", str(case), "-o", str(one), "-q")
    assert r1.returncode == 0, r1.stderr
    r2 = mpi_cosim("run", str(case), "-o", str(two), "-q")
    assert r2.returncode == 0, r2.stderr
    assert_same_run_files(one, two)


@pytest.mark.parametrize("where", ["a_extra", "b_extra"])
def test_exception_on_one_rank_ends_both_with_its_message(write_case, tmp_path, where):
    case = write_case(ode_case(t_end=1.0, **{where: "crash_at = 0.3"}))
    start = time.monotonic()
    r = mpi_cosim("run", str(case), "-o", str(tmp_path / "x.h5"), "-q", timeout=60)
    assert time.monotonic() - start < 30
    assert r.returncode != 0
    rank = 0 if where == "a_extra" else 1
    assert f"error on rank {rank}" in r.stderr
    assert "injected crash" in r.stderr
    # one message: the other rank ends without repeating it
    assert r.stderr.count("cosim: error") == 1, r.stderr
    # the failing rank waits for the writer to set the status before it leaves (leaving at
    # once made the launcher kill the writer's rank first under load: status 'killed')
    status = read_status(tmp_path / "x.h5")
    assert not status.startswith("killed") and "injected crash" in status, status


@pytest.mark.parametrize("bad", ["missing file", "bad setting"])
def test_an_error_in_the_case_file_is_said_once_with_exit_2(write_case, tmp_path, bad):
    """Every rank reads the case and finds the same error: one message (rank 0's), exit 2."""
    case = write_case(ode_case(t_end=0.5))
    args = ([str(tmp_path / "none.toml")] if bad == "missing file"
            else [str(case), "--set", "case.dt=-1"])
    r = mpi_cosim("run", *args, "-o", str(tmp_path / "x.h5"), "-q", timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("cosim: error") == 1, r.stderr
    assert ("file not found" if bad == "missing file" else "case.dt") in r.stderr, r.stderr


@pytest.mark.parametrize("scheme", ["serial", "parallel", "implicit"])
@pytest.mark.parametrize("rank", [0, 1])
def test_divergence_on_one_rank_ends_both_and_keeps_the_last_good_state(
        write_case, tmp_path, rank, scheme):
    """The failing rank waited for the other's part of the last good state while the other
    waited for its interface data: both slept for ever. Now both undo the step, the last good
    state is written as in one process, and the run ends with one message."""
    where = "a_extra" if rank == 0 else "b_extra"
    case = write_case(ode_case(t_end=1.0, interval=0.2, scheme=scheme,
                               **{where: "fail_at = 0.405"}))
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    r1 = run_cosim("run", str(case), "-o", str(one), "-q")
    assert r1.returncode == 1, r1.stderr
    start = time.monotonic()
    r2 = mpi_cosim("run", str(case), "-o", str(two), "-q", timeout=60)
    assert time.monotonic() - start < 20
    assert r2.returncode == 1, r2.stderr
    assert "Traceback" not in r2.stderr
    lines = [ln for ln in r2.stderr.splitlines() if ln.startswith("cosim: error")]
    solver = "a" if rank == 0 else "b"
    assert len(lines) == 1, r2.stderr
    assert f"rank {rank} (solver {solver})" in lines[0]
    assert f"solver '{solver}'" in lines[0] and "injected failure" in lines[0]
    assert_same_run_files(one, two)
    assert read_status(two) == read_status(one)
    for path in (one, two):
        ck = read_checkpoint(path.with_name(path.stem + ".lastgood.ckpt.h5"))
        assert ck["step"] == 40 and abs(ck["time"] - 0.4) < 1e-12


@pytest.mark.parametrize("victim", [0, 1])
def test_sigkill_of_one_rank_ends_the_other_within_10_s(write_case, tmp_path, victim):
    import re

    case = write_case(ode_case(t_end=100.0, dt=0.01, interval=0.05, b_extra="sleep = 0.002"))
    out = tmp_path / "k.h5"
    proc = subprocess.Popen([MPIRUN, "-n", "2", *cosim_cmd(), "run", str(case), "-o",
                             str(out), "-q"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    # rank 0 names every rank's process at start: "rank 1 (solver b) pid 1234"
    layout = proc.stderr.readline()
    pids = {int(r): int(p) for r, p in re.findall(r"rank (\d) \(solver \w+\) pid (\d+)", layout)}
    assert set(pids) == {0, 1}, layout
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # both ranks are stepping once records appear
        try:
            import h5py

            with h5py.File(out, "r", libver="latest", swmr=True, locking=False) as f:
                if f["b/series/time"].shape[0] >= 3:
                    break
        except (OSError, KeyError):
            pass
        time.sleep(0.05)
    os.kill(pids[victim], signal.SIGKILL)
    killed_at = time.monotonic()
    try:
        rest_out, rest_err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the other rank did not end within 10 s of the kill")
    assert time.monotonic() - killed_at < 10
    assert proc.returncode != 0
    # the launcher ends the other rank with SIGKILL at once, so no rank can say which one
    # died: the run file's writer process (which outlives them) says it on the launcher's
    # stderr, in one line that names the rank, its solver and the run file
    errors = [ln for ln in rest_err.splitlines() if ln.startswith("cosim: error")]
    assert len(errors) == 1, rest_err
    assert f"rank {victim} (solver {'ab'[victim]}, pid {pids[victim]})" in errors[0], errors
    assert "without a message" in errors[0] and str(out) in errors[0], errors
    status = wait_for_status(out)
    assert status == (f"killed: rank {victim} (solver {'ab'[victim]}, pid {pids[victim]}) "
                      "ended first") or f"rank {victim} (solver" in status, status


def test_a_rank_without_a_solver_waits_for_the_writer(write_case, tmp_path):
    """A one-solver case under two ranks: rank 1 has nothing to step, so it used to finish at
    once and sit in MPI_Finalize, alive, while its records were still undelivered; the writer
    then waited for them for ever (the exit flush gives up after 10 s, so the run lasts 11 s)."""
    case = write_case(f"""
[case]
t_end = 11.0
dt = 0.02

[solvers.a]
type = "ode"
matrix = {ODE_MATRIX}
x0 = [1.0, 0.0, 0.5]
own = [0, 1, 2]
sleep = 0.02

[output]
interval = 0.2
""")
    out = tmp_path / "one.h5"
    r = mpi_cosim("run", str(case), "-o", str(out), "-q", timeout=60)
    assert r.returncode == 0, r.stderr
    assert "rank 1 (no solver)" in r.stderr
    assert read_status(out) == "finished"
    assert read_snapshots(out, "a")[-1][0] == pytest.approx(11.0)
