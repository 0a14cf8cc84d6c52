"""`cosim check` on broken case files: a short message naming the problem, exit 2, no traceback."""

import os

import pytest

from tests.conftest import ode_case, run_cosim

GOOD = ode_case()


def broken(kind: str, tmp_path) -> str:
    if kind == "unknown key":
        return GOOD.replace("[case]\n", "[case]\nbanana = 1\n")
    if kind == "misspelt key":
        return GOOD.replace("t_end =", "t_edn =")
    if kind == "wrong type":
        return GOOD.replace("dt = 0.01", 'dt = "small"')
    if kind == "zero time step":
        return GOOD.replace("dt = 0.01", "dt = 0.0")
    if kind == "negative time step":
        return GOOD.replace("dt = 0.01", "dt = -0.01")
    if kind == "end before start":
        return GOOD.replace("t_end = 1.0", "t_end = 1.0\nt_start = 2.0")
    if kind == "missing solver section":
        head, _, tail = GOOD.partition("[solvers.a]")
        return head + "[coupling]" + tail.split("[coupling]", 1)[1]
    if kind == "no solvers at all":
        return "[case]\nt_end = 1.0\ndt = 0.1\n[solvers]\n"
    if kind == "unknown plugin":
        return GOOD.replace('type = "ode"', 'type = "odee"', 1)
    if kind == "TOML syntax error":
        return GOOD.replace("dt = 0.01", "dt = = 0.01")
    if kind == "exchange to a missing boundary":
        return GOOD.replace('target = "b.link"', 'target = "b.lnk"')
    if kind == "exchange to a missing solver":
        return GOOD.replace('target = "b.link"', 'target = "c.link"')
    if kind == "output directory does not exist":
        return GOOD.replace("[output]\n", f'[output]\npath = "{tmp_path}/nowhere/run.h5"\n')
    if kind == "bad transfer":
        return GOOD.replace('target = "b.link"\n',
                            'target = "b.link"\ntransfers = [{type = "smooth"}]\n', 1)
    if kind == "interval not a multiple of dt":
        return GOOD.replace("interval = 0.1", "interval = 0.015", 1)
    if kind == "solver setting out of range":
        return GOOD.replace("own = [0]", "own = [7]")
    raise KeyError(kind)


CASES = {
    "unknown key": ("case.banana", "unknown key"),
    "misspelt key": ("case.t_edn", "did you mean 't_end'"),
    "wrong type": ("case.dt", "expected a number"),
    "zero time step": ("case.dt", "must be > 0"),
    "negative time step": ("case.dt", "must be > 0"),
    "end before start": ("case.t_end", "later than t_start"),
    "missing solver section": ("solvers", "the case has no [solvers] section"),
    "no solvers at all": ("solvers", "no solver defined"),
    "unknown plugin": ("solvers.a.type", "unknown solver type 'odee'"),
    "TOML syntax error": ("", "TOML syntax error"),
    "exchange to a missing boundary": ("exchange[0].target", "did you mean 'link'"),
    "exchange to a missing solver": ("exchange[0].target", "no solver 'c'"),
    "output directory does not exist": ("output.path", "does not exist"),
    "bad transfer": ("exchange[0].transfers[0].type", "unknown transfer operator 'smooth'"),
    "interval not a multiple of dt": ("output.interval", "not a multiple of case.dt"),
    "solver setting out of range": ("solvers.a.own", "distinct indices"),
}


@pytest.mark.parametrize("kind", sorted(CASES))
def test_check_reports_broken_case(kind, tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(broken(kind, tmp_path), encoding="utf-8")
    key, words = CASES[kind]
    r = run_cosim("check", str(path))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert str(path) in r.stderr
    if key:
        assert f"key '{key}'" in r.stderr, r.stderr
    assert words in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) <= 2


def test_check_reports_unreadable_file(tmp_path):
    missing = tmp_path / "nope.toml"
    r = run_cosim("check", str(missing))
    assert r.returncode == 2 and "file not found" in r.stderr and "Traceback" not in r.stderr
    r = run_cosim("check", str(tmp_path))  # a directory
    assert r.returncode == 2 and "is a directory" in r.stderr


def test_check_accepts_a_good_case(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(GOOD, encoding="utf-8")
    r = run_cosim("check", str(path))
    assert r.returncode == 0, r.stderr
    assert "OK" in r.stdout and "100 steps" in r.stdout


def test_run_with_a_broken_case_exits_2_without_traceback(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(broken("misspelt key", tmp_path), encoding="utf-8")
    r = run_cosim("run", str(path), "-o", str(tmp_path / "x.h5"))
    assert r.returncode == 2 and "Traceback" not in r.stderr and "t_edn" in r.stderr


def test_run_keeps_the_thread_count_of_the_environment(monkeypatch):
    """``OPENBLAS_NUM_THREADS=1 cosim run`` (no --threads) must leave BLAS on one thread (it
    was set to cores / ranks, 2 on the development machine, whatever the environment said)."""
    import numpy  # noqa: F401  (its OpenBLAS pool)
    from threadpoolctl import threadpool_info, threadpool_limits

    from cosim.cli import _pin_threads

    blas_before = max((p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"),
                      default=None)
    for key in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        # setenv first so that the undo also removes what _pin_threads writes: a
        # NUMBA_NUM_THREADS left in this process's environment makes numba refuse every
        # later compilation once its pool runs with another size (CI has none exported)
        monkeypatch.setenv(key, "0")
        monkeypatch.delenv(key)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    try:
        assert _pin_threads(None) == 1
        assert all(p["num_threads"] == 1 for p in threadpool_info() if p["user_api"] == "blas")
    finally:
        if blas_before is not None:
            threadpool_limits(limits=blas_before, user_api="blas")


def test_run_gives_numba_one_thread_unless_asked_and_blas_one(monkeypatch):
    """numba's pool: one thread by default, ``--threads N`` gives it N; BLAS stays on one
    thread (on more, OpenBLAS changes the last bits of the results with the thread count)."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from cosim.cli import _pin_threads

    blas_before = max((p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"),
                      default=None)
    for key in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                "MKL_NUM_THREADS"):
        monkeypatch.setenv(key, "0")     # so that the undo removes what _pin_threads writes
        monkeypatch.delenv(key)
    monkeypatch.setattr("os.cpu_count", lambda: 4)
    try:
        assert _pin_threads(None) == 1
        assert os.environ["NUMBA_NUM_THREADS"] == "1"
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
        assert _pin_threads(3) == 1
        assert os.environ["NUMBA_NUM_THREADS"] == "3"
        assert all(p["num_threads"] == 1 for p in threadpool_info() if p["user_api"] == "blas")
    finally:
        if blas_before is not None:
            threadpool_limits(limits=blas_before, user_api="blas")


def test_run_keeps_a_blas_count_of_the_environment_beside_numbas(monkeypatch):
    """``NUMBA_NUM_THREADS=2 OPENBLAS_NUM_THREADS=1 cosim run``: numba on 2, BLAS on 1 (the
    pools numpy loaded were raised to numba's 2 before)."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from cosim.cli import _pin_threads

    blas_before = max((p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"),
                      default=None)
    for key in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.setenv(key, "0")     # so that the undo removes what _pin_threads writes
        monkeypatch.delenv(key)
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
    try:
        assert _pin_threads(None) == 1
        assert os.environ["NUMBA_NUM_THREADS"] == "2"
        assert os.environ["OMP_NUM_THREADS"] == "1"
        assert all(p["num_threads"] == 1 for p in threadpool_info() if p["user_api"] == "blas")
    finally:
        if blas_before is not None:
            threadpool_limits(limits=blas_before, user_api="blas")


@pytest.mark.parametrize("given", [None, "12"])
def test_openblas_threads_sleep_unless_told_otherwise(given):
    """Importing cosim before numpy sets OPENBLAS_THREAD_TIMEOUT=4 (OpenBLAS's idle threads
    spinning after every call took the cores from numba: 208 instead of 70 ms per sub-step in
    case (b) on 2 threads); a value in the environment wins."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_THREAD_TIMEOUT"}
    if given:
        env["OPENBLAS_THREAD_TIMEOUT"] = given
    out = subprocess.run([sys.executable, "-c", "import cosim, os; "
                          "print(os.environ['OPENBLAS_THREAD_TIMEOUT'])"],
                         env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == (given or "4")
