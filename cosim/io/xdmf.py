"""XDMF sidecar so that the snapshots in a run file open in ParaView (File > Open, .xdmf).

One temporal collection per solver; each snapshot is a Polyvertex grid whose geometry and
attributes are hyperslabs of the ragged datasets in the HDF5 file (no data is copied).
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py


def _slab(
    h5name: str,
    path: str,
    start: int,
    count: int,
    ncomp: int,
    total: int,
    dtype: str,
    precision: int = 8,
) -> str:
    dims = f"{count} {ncomp}" if ncomp > 1 else f"{count}"
    full = f"{total} {ncomp}" if ncomp > 1 else f"{total}"
    start_s = f"{start} 0" if ncomp > 1 else f"{start}"
    stride = "1 1" if ncomp > 1 else "1"
    cnt = f"{count} {ncomp}" if ncomp > 1 else f"{count}"
    rank = 2 if ncomp > 1 else 1
    return (
        f'<DataItem ItemType="HyperSlab" Dimensions="{dims}" Type="HyperSlab">'
        f'<DataItem Dimensions="3 {rank}" Format="XML">{start_s} {stride} {cnt}</DataItem>'
        f'<DataItem Dimensions="{full}" NumberType="{dtype}" Precision="{precision}" Format="HDF">'
        f"{h5name}:{path}</DataItem></DataItem>"
    )


def write_xdmf(h5: str | Path | h5py.File, xdmf_path: str | Path | None = None) -> Path:
    """Write (atomically replace) the XDMF file describing every snapshot in a run file.

    ``h5`` is the run file's path, or the open file itself (the writer passes its own handle:
    HDF5 does not let one process open a file it is writing a second time)."""
    if isinstance(h5, h5py.File):
        return _write(h5, Path(h5.filename), xdmf_path)
    from .hdf5 import open_run_file

    with open_run_file(h5, "r") as f:
        return _write(f, Path(h5), xdmf_path)


def _write(f: h5py.File, h5path: Path, xdmf_path: str | Path | None) -> Path:
    xdmf_path = Path(xdmf_path) if xdmf_path else h5path.with_suffix(".xdmf")
    h5name = os.path.relpath(h5path, xdmf_path.parent)
    parts = ['<?xml version="1.0" ?>', '<Xdmf Version="3.0">', "<Domain>"]
    for solver in f:
        if solver in ("meta", "coupling") or "snapshots" not in f[solver]:
            continue
        s = f[f"{solver}/snapshots"]
        times = s["time"][:]
        off = s["offset"][:]
        total = int(off[len(times)]) if len(times) else 0
        names = [k for k in s if k not in ("time", "offset", "points")]
        # each dataset's type looked up once, not once per snapshot: h5py's lookups made the
        # sidecar's rewrite at every output grow to ~60 ms by 20 snapshots (quadratic in a run)
        types = {k: ("Int" if s[k].dtype.kind in "iub" else "Float", s[k].dtype.itemsize)
                 for k in names}
        parts.append(
            f'<Grid Name={quoteattr(solver)} GridType="Collection" CollectionType="Temporal">'
        )
        for i, t in enumerate(times):
            start, count = int(off[i]), int(off[i + 1] - off[i])
            parts.append(f'<Grid Name="{solver}_{i}" GridType="Uniform">')
            parts.append(f'<Time Value="{float(t)!r}"/>')
            parts.append(f'<Topology TopologyType="Polyvertex" NumberOfElements="{count}"/>')
            parts.append('<Geometry GeometryType="XY">')
            parts.append(
                _slab(h5name, f"/{solver}/snapshots/points", start, count, 2, total, "Float")
            )
            parts.append("</Geometry>")
            for k in names:
                kind, size = types[k]
                parts.append(
                    f'<Attribute Name={quoteattr(k)} AttributeType="Scalar" Center="Node">'
                )
                parts.append(
                    _slab(
                        h5name,
                        f"/{solver}/snapshots/{k}",
                        start,
                        count,
                        1,
                        total,
                        kind,
                        size,
                    )
                )
                parts.append("</Attribute>")
            parts.append("</Grid>")
        parts.append("</Grid>")
    parts += ["</Domain>", "</Xdmf>", ""]
    tmp = xdmf_path.with_name(xdmf_path.name + ".tmp")
    tmp.write_text("\n".join(parts), encoding="utf-8")
    os.replace(tmp, xdmf_path)
    return xdmf_path
