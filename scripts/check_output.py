#!/usr/bin/env python3
"""Check a flem output file and the XDMF index beside it.

Usage:  python3 scripts/check_output.py path/to/run.h5

Checks, with h5py, the root attributes, the shapes and types of /mesh, of every
frame's datasets and of /time and /step (one entry per frame, /time finite and
non-decreasing); then reads path/to/run.xdmf with meshio's
XDMF TimeSeriesReader and compares its mesh, its time steps and the point
positions of the last step with the .h5 file. Where frames carry the optional
corner stresses (`[output] corner_stress = true`), checks their shape, type,
centre and finiteness, and that the XDMF index offers them as point data. When
the vtk package is
installed, it also reads the last step with VTK's vtkXdmfReader (ParaView's
legacy XDMF reader).

Exits 0 and prints "output check: OK (N frames)" on success, exits 1 with a
message otherwise. Needs numpy, h5py and meshio (pip install h5py meshio).

A sample file to try it on is written by a test of flem-io:

    FLEM_OUTPUT_SAMPLE=/tmp/sample.h5 cargo test -p flem-io --lib \\
        output::xdmf::tests::write_sample_for_check_script -- --ignored
"""

import pathlib
import sys

FORMAT_VERSION = 1


class CheckError(Exception):
    pass


def need(cond, msg):
    if not cond:
        raise CheckError(msg)


def text(v):
    """An HDF5 string attribute as str (h5py returns fixed-length ones as bytes)."""
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if hasattr(v, "tobytes") and getattr(v, "dtype", None) is not None and v.dtype.kind == "S":
        return v.tobytes().decode("utf-8")
    need(isinstance(v, str), f"expected a string, found {v!r}")
    return v


def check_h5(path, np, h5py):
    with h5py.File(path, "r") as f:
        a = f.attrs
        for name in ("format", "format_version", "flem_version", "scenario"):
            need(name in a, f"root attribute `{name}` is missing")
        need(text(a["format"]) == "flem", f"root attribute format is {a['format']!r}, not 'flem'")
        version = int(a["format_version"])
        need(1 <= version <= FORMAT_VERSION, f"format_version {version} is not supported")
        text(a["flem_version"])
        text(a["scenario"])

        mesh = f["mesh"]
        en = mesh["element_nodes"]
        need(en.ndim == 2 and en.shape[1] == 4, f"/mesh/element_nodes has shape {en.shape}")
        need(en.dtype == np.uint32, f"/mesh/element_nodes is {en.dtype}, not uint32")
        ne = en.shape[0]
        nn = mesh["junction"].shape[0]
        need(ne > 0, "the mesh has no elements")
        need(nn == 4 * ne, f"/mesh/junction has {nn} entries, expected 4*{ne}")
        need(mesh["junction"].ndim == 1, "/mesh/junction is not 1-D")
        need(mesh["material"].shape == (ne,), f"/mesh/material has shape {mesh['material'].shape}")
        ref = mesh["reference_position"]
        need(ref.shape == (nn, 2) and ref.dtype == np.float64,
             f"/mesh/reference_position has shape {ref.shape} and type {ref.dtype}")
        ids = en[()]
        need(int(ids.max()) < nn, "/mesh/element_nodes holds ids past the element nodes")

        time = f["time"][()]
        step = f["step"][()]
        need(time.ndim == 1 and time.dtype == np.float64, "/time is not a 1-D f64 dataset")
        need(step.ndim == 1 and step.shape == time.shape,
             f"/step has shape {step.shape}, /time {time.shape}")
        n = time.shape[0]
        need(np.all(np.isfinite(time)), "/time holds non-finite values")
        need(np.all(np.diff(time) >= 0), "/time is not non-decreasing")

        frames = f["frames"]
        need(len(frames) == n, f"/frames holds {len(frames)} groups, /time {n} entries")
        expected = {
            "position": (nn, 2),
            "displacement": (nn, 2),
            "velocity": (nn, 2),
            "stress": (ne, 4),
        }
        for k in range(n):
            name = f"frames/{k:06d}"
            need(name in f, f"/{name} is missing")
            g = f[name]
            for attr in ("time", "step", "stage", "stage_name"):
                need(attr in g.attrs, f"/{name} has no attribute `{attr}`")
            need(float(g.attrs["time"]) == time[k],
                 f"/{name} time {g.attrs['time']} differs from /time[{k}] = {time[k]}")
            need(int(g.attrs["step"]) == int(step[k]), f"/{name} step differs from /step[{k}]")
            text(g.attrs["stage_name"])
            for ds_name, shape in expected.items():
                need(ds_name in g, f"/{name}/{ds_name} is missing")
                ds = g[ds_name]
                need(ds.shape == shape and ds.dtype == np.float64,
                     f"/{name}/{ds_name} has shape {ds.shape} and type {ds.dtype}, "
                     f"expected {shape} float64")
            if "corner_stress" in g:
                cs = g["corner_stress"]
                need(cs.shape == (nn, 4) and cs.dtype == np.float64,
                     f"/{name}/corner_stress has shape {cs.shape} and type {cs.dtype}, "
                     f"expected ({nn}, 4) float64")
                need("center" in cs.attrs and text(cs.attrs["center"]) == "node",
                     f"/{name}/corner_stress is not node-centred")
                need(np.all(np.isfinite(cs[()])), f"/{name}/corner_stress holds non-finite values")
            for ds_name, ds in g.items():
                center = text(ds.attrs["center"]) if "center" in ds.attrs else "other"
                rows = {"node": nn, "cell": ne}.get(center)
                if rows is not None:
                    need(ds.shape[0] == rows,
                         f"/{name}/{ds_name} is {center}-centred with {ds.shape[0]} rows, "
                         f"expected {rows}")
        last_position = f[f"frames/{n - 1:06d}/position"][()] if n else None
        first_position = f["frames/000000/position"][()] if n else None
        corner_frames = {k for k in range(n) if "corner_stress" in f[f"frames/{k:06d}"]}
        return ids, time, first_position, last_position, corner_frames


def check_xdmf(xdmf, np, meshio, ids, time, first_position, last_position, corner_frames):
    need(xdmf.exists(), f"{xdmf} does not exist")
    with meshio.xdmf.TimeSeriesReader(str(xdmf)) as reader:
        points, cells = reader.read_points_cells()
        need(len(cells) == 1 and cells[0].type == "quad",
             f"expected one block of quads, found {[c.type for c in cells]}")
        need(np.array_equal(cells[0].data, ids), "the XDMF topology differs from /mesh/element_nodes")
        need(np.array_equal(points, first_position),
             "the XDMF mesh points differ from /frames/000000/position")
        need(reader.num_steps == len(time),
             f"the XDMF index has {reader.num_steps} steps, /time {len(time)}")
        point_data = {}
        for k in range(reader.num_steps):
            t, point_data, cell_data = reader.read_data(k)
            if k in corner_frames:
                need("corner_stress" in point_data,
                     f"XDMF step {k} has no point data `corner_stress`")
                need(point_data["corner_stress"].shape == (len(first_position), 4),
                     f"XDMF step {k}: corner_stress has shape "
                     f"{point_data['corner_stress'].shape}")
            need(t == time[k], f"XDMF step {k} has time {t}, /time has {time[k]}")
            for name in ("position", "displacement", "velocity"):
                need(name in point_data, f"XDMF step {k} has no point data `{name}`")
            need("stress" in cell_data, f"XDMF step {k} has no cell data `stress`")
        need(np.array_equal(point_data["position"], last_position),
             "the point positions of the last XDMF step differ from the .h5 file")


def check_vtk_xdmf2(xdmf, np, time, ne, nn, last_position):
    """Optional: ParaView's legacy XDMF reader (VTK's vtkXdmfReader), when the
    vtk Python package is installed."""
    try:
        from vtkmodules.vtkIOXdmf2 import vtkXdmfReader
        from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkLogger
    except ImportError:
        return
    # A 4-component "Vector" makes it warn that it cannot be the active vector.
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    reader = vtkXdmfReader()
    reader.SetFileName(str(xdmf))
    reader.UpdateInformation()
    steps = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    need(steps is not None and len(steps) == len(np.unique(time)),
         f"vtkXdmfReader sees {0 if steps is None else len(steps)} time steps")
    reader.UpdateTimeStep(float(time[-1]))
    grid = reader.GetOutputDataObject(0)
    need(grid.GetNumberOfPoints() == nn and grid.GetNumberOfCells() == ne,
         f"vtkXdmfReader reads {grid.GetNumberOfPoints()} points, {grid.GetNumberOfCells()} cells")
    stress = grid.GetCellData().GetArray("stress")
    need(stress is not None and stress.GetNumberOfTuples() == ne
         and stress.GetNumberOfComponents() == 4,
         "vtkXdmfReader does not read stress as one 4-component tuple per element")
    points = vtk_to_numpy(grid.GetPoints().GetData())[:, :2]
    need(np.array_equal(points, last_position),
         "vtkXdmfReader's points of the last step differ from the .h5 file")


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = pathlib.Path(argv[1])
    try:
        import numpy as np
        import h5py
        import meshio
    except ImportError as e:
        print(f"output check: FAILED: {e} (pip install h5py meshio)", file=sys.stderr)
        return 1
    try:
        need(path.exists(), f"{path} does not exist")
        ids, time, first, last, corner_frames = check_h5(path, np, h5py)
        if len(time) > 0:
            xdmf = path.with_suffix(".xdmf")
            check_xdmf(xdmf, np, meshio, ids, time, first, last, corner_frames)
            check_vtk_xdmf2(xdmf, np, time, ids.shape[0], 4 * ids.shape[0], last)
    except CheckError as e:
        print(f"output check: FAILED: {path}: {e}", file=sys.stderr)
        return 1
    except (OSError, KeyError, ValueError) as e:
        print(f"output check: FAILED: {path}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    corners = f", corner stresses in {len(corner_frames)}" if corner_frames else ""
    print(f"output check: OK ({len(time)} frames{corners})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
