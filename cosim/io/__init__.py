"""Output: the HDF5 run file, its XDMF sidecar for ParaView, and checkpoint files."""

from .checkpoint import read_checkpoint, write_checkpoint
from .hdf5 import RunFileWriter, read_snapshots, run_file_info
from .writer import RunWriter
from .xdmf import write_xdmf

__all__ = ["RunFileWriter", "RunWriter", "read_checkpoint", "read_snapshots", "run_file_info",
           "write_checkpoint", "write_xdmf"]
