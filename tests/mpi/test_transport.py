"""The MPI transport hands data over without waiting for the receiver, and the receiver gets it
while the sender computes (what keeps the serial scheme's cost on two ranks near one process's).

MPICH moves mid-sized messages (about 8 to 16 KiB, the size of our interface data) through
shared-memory cells that need the sender's progress; a sender busy in a kernel without MPI calls
then stalls its receiver for the whole of that work. `cosim.parallel` lowers MPICH's threshold for
direct cross-memory reads so the receiver takes such a message on its own.
"""

import subprocess
import sys
import textwrap

import pytest

from tests.conftest import mpirun

pytestmark = pytest.mark.mpi

MPIRUN = mpirun()
if MPIRUN is None:
    pytest.skip("mpirun not found", allow_module_level=True)

SCRIPT = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from cosim.parallel import MPITransport

    t = MPITransport()
    busy = 1.0  # s of work without MPI calls after each send
    for size in (1_000, 8_000, 16_000, 40_000):  # bytes: eager, cells, cells, direct
        payload = np.arange(size // 8, dtype=float)
        t.barrier()
        if t.rank == 0:
            start = time.monotonic()
            t.send((start, payload), 1)
            posted = time.monotonic() - start
            end = time.monotonic() + busy
            while time.monotonic() < end:  # compute, no MPI calls
                pass
            took = t.recv(1)
            print(f"size {size} posted_in {posted:.4f} received_after {took:.4f}", flush=True)
        else:
            start, got = t.recv(0)
            took = time.monotonic() - start  # one clock for both ranks on one host
            assert np.array_equal(got, payload)
            t.send(took, 0)
    t.barrier()
    """
)


def test_a_message_is_taken_while_its_sender_computes(tmp_path):
    script = tmp_path / "handover.py"
    script.write_text(SCRIPT)
    r = subprocess.run([MPIRUN, "-n", "2", sys.executable, str(script)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines() if line.startswith("size")]
    assert len(rows) == 4, r.stdout
    for row in rows:
        size, posted, received = int(row[1]), float(row[3]), float(row[5])
        # the send returns at once, and the receiver has the data long before the sender's
        # 1 s of work ends (a stalled hand-over takes the whole second)
        assert posted < 0.1, f"{size} B: send took {posted:.3f} s"
        assert received < 0.5, f"{size} B: received after {received:.3f} s"
