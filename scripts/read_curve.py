"""Reads the push-displacement curve of a flem run (the paper's example) with h5py.

    python3 scripts/read_curve.py data/paper_example/paper_example.h5

While the run is going, set HDF5_USE_FILE_LOCKING=FALSE.
"""
import sys

import h5py

with h5py.File(sys.argv[1], "r") as f:
    delta = f["history/delta/value"][:]  # m, forced displacement of node a
    push = f["history/push/value"][:]  # N/m, sum of the x reactions of the driven nodes
    time = f["history/push/time"][:]
print(f"{'t [s]':>8} {'delta [mm]':>11} {'push [N/m]':>11}")
for t, d, p in list(zip(time, delta, push))[:: max(1, len(time) // 20)]:
    print(f"{t:8.3f} {1e3 * d:11.4f} {p:11.1f}")
print(f"peak {push.max():.1f} N/m at delta = {1e3 * delta[push.argmax()]:.3f} mm; "
      f"last {push[-1]:.1f} N/m at {1e3 * delta[-1]:.4f} mm")
