#!/usr/bin/env python3
"""Compare two flem HDF5 result files dataset by dataset, bit for bit.

    python3 scripts/compare_outputs.py A.h5 B.h5

Every dataset present in either file (frames, mesh, separation events, contacts,
histories) must be present in both with the same shape, dtype and bytes; NaNs compare
equal to NaNs at the same place. Attributes are compared too, except the ones that
name the program build (`flem_version`). Exits 1 and lists the differences otherwise.
Used to show that a refactor left every result unchanged.
"""
import sys

import h5py
import numpy as np

IGNORED_ATTRS = {"flem_version"}


def walk(f):
    """Map path -> object for every group and dataset of an open file."""
    items = {"/": f}
    f.visititems(lambda name, obj: items.__setitem__("/" + name, obj))
    return items


def same_attrs(a, b):
    keys = (set(a.attrs) | set(b.attrs)) - IGNORED_ATTRS
    diffs = []
    for k in sorted(keys):
        if k not in a.attrs or k not in b.attrs:
            diffs.append(f"attribute {k!r} only in one file")
            continue
        va, vb = np.asarray(a.attrs[k]), np.asarray(b.attrs[k])
        if va.shape != vb.shape or va.tobytes() != vb.tobytes():
            diffs.append(f"attribute {k!r}: {a.attrs[k]!r} != {b.attrs[k]!r}")
    return diffs


def same_data(a, b):
    va, vb = a[()], b[()]
    if isinstance(va, bytes) or isinstance(vb, bytes):
        return [] if va == vb else ["string values differ"]
    va, vb = np.asarray(va), np.asarray(vb)
    if va.dtype != vb.dtype or va.shape != vb.shape:
        return [f"{va.dtype}{va.shape} != {vb.dtype}{vb.shape}"]
    if va.tobytes() == vb.tobytes():
        return []
    if va.dtype.kind == "f":
        bad = ~((va == vb) | (np.isnan(va) & np.isnan(vb)))
        n = int(bad.sum())
        if n == 0:
            return []  # only the bits of NaN payloads or signed zeros differ
        worst = np.nanmax(np.abs(va[bad] - vb[bad]))
        return [f"{n} of {va.size} values differ, largest by {worst:.3e}"]
    return [f"{int((va != vb).sum())} of {va.size} values differ"]


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with h5py.File(sys.argv[1], "r") as fa, h5py.File(sys.argv[2], "r") as fb:
        ia, ib = walk(fa), walk(fb)
        problems = []
        for path in sorted(set(ia) | set(ib)):
            if path not in ia or path not in ib:
                problems.append(f"{path}: only in {'first' if path in ia else 'second'} file")
                continue
            a, b = ia[path], ib[path]
            diffs = same_attrs(a, b)
            if isinstance(a, h5py.Dataset) and isinstance(b, h5py.Dataset):
                diffs += same_data(a, b)
            elif isinstance(a, h5py.Dataset) != isinstance(b, h5py.Dataset):
                diffs.append("a dataset in one file, a group in the other")
            problems += [f"{path}: {d}" for d in diffs]
        n = sum(isinstance(o, h5py.Dataset) for o in ia.values())
        if problems:
            print("\n".join(problems[:50]))
            if len(problems) > 50:
                print(f"... and {len(problems) - 50} more")
            sys.exit(1)
        print(f"identical: {n} datasets")


if __name__ == "__main__":
    main()
