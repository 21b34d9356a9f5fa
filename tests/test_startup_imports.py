"""The command line starts without the heavy libraries (issue 13: start-up ≤ 1.5 s): every command imports
what it runs inside its function. Checked in a fresh interpreter, since this test session has imported them."""

import os
import subprocess
import sys

HEAVY = ("scipy", "matplotlib", "cv2", "mujoco", "pyoctomap", "statsmodels", "pandas", "numba", "evo", "mcap")


def _imported_roots(statement: str) -> set[str]:
    code = f"{statement}; import sys; print(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "OPENBLAS_NUM_THREADS": "1"}, check=True)
    return set(proc.stdout.split())


def test_importing_the_command_line_leaves_the_heavy_libraries_unloaded():
    roots = _imported_roots("import uavgnc.cli.main")
    assert "typer" in roots  # the probe sees what the command line imports
    assert sorted(roots & set(HEAVY)) == []


def test_the_scripted_flights_load_mujoco_but_neither_scipy_nor_numba():
    # the probe sees a heavy library a command imports; a ground-truth flight needs no EKF2 kernels (numba) and
    # no battery calibration root finder (scipy)
    roots = _imported_roots("import uavgnc.cli.main, uavgnc.cli.sim_scripted")
    assert "mujoco" in roots
    assert not {"numba", "scipy"} & roots
