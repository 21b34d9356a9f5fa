"""Estimate and ground-truth trajectories: reading (evo), association, alignment, APE, per-axis errors.

Formats: ``tum`` (``t x y z qx qy qz qw``), ``kitti`` (12 floats a line, row-major 3×4 [R|t], with a separate
time-stamps file), ``euroc`` (EuRoC ``state_groundtruth_estimate`` / ``data.csv``, ns time stamps) — all read
with ``evo.tools.file_interface`` — and ``csv``: a comma-separated file with a header holding ``t``
(or ``time``/``timestamp``) [s], ``x``, ``y``, ``z`` [m] and optionally ``qw qx qy qz``.

Association is evo's nearest-time matching (``max_diff`` [s]); alignment is ``none``, ``origin`` (first pose
of the estimate onto the first of the reference) or ``se3`` (Umeyama, no scale). Errors are
``p_est − p_ref`` in the reference (world) frame, per axis.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from evo.core import metrics, sync
from evo.core.geometry import GeometryException
from evo.core.trajectory import PoseTrajectory3D
from evo.tools import file_interface
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.text_files import TextFileError, read_text

Array = NDArray[np.float64]
FORMATS = ("tum", "kitti", "euroc", "csv")
ALIGNMENTS = ("none", "origin", "se3")


class TrajectoryError(ValueError):
    """A trajectory that cannot be used (unreadable, unsorted, no overlap, ...)."""


def check_timestamps(t: ArrayLike, name: str, lines: list[int] | None = None) -> None:
    """Raise ``TrajectoryError`` unless time stamps are finite and strictly increasing; ``lines``: the file line
    of each pose, to name the line (else the pose index)."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise TrajectoryError(f"{name} has {t.size} poses: need at least 2")
    if not np.all(np.isfinite(t)):
        raise TrajectoryError(f"{name} has non-finite time stamps")
    line_of = lines if lines is not None and len(lines) == t.size else None

    def at(i: int) -> str:
        return f"line {line_of[i]}" if line_of is not None else f"pose {i}"

    d = np.diff(t)
    if np.any(d == 0):
        i = int(np.argmax(d == 0))
        raise TrajectoryError(f"{name} has duplicate time stamps ({t[i]:.6f} s at {at(i)} and {at(i + 1)}); "
                              "--drop-duplicates keeps the first of each")
    if np.any(d < 0):
        i = int(np.argmax(d < 0))
        raise TrajectoryError(f"{name} time stamps are not sorted ({t[i + 1]:.6f} s after {t[i]:.6f} s at "
                              f"{at(i + 1)})")


#: The largest coordinate a pose may have [m] (beyond any map; squares of larger values lose all precision).
MAX_COORD_M = 1e9
#: How far a quaternion's norm, or a rotation matrix's RᵀR, may be from unit before the pose is refused.
ROTATION_TOL = 0.01


def _text(path: Path, what: str) -> str:
    """The UTF-8 text of ``path``; a directory, a missing or a binary file raises ``TrajectoryError``."""
    try:
        return read_text(path, f"{what} file")
    except TextFileError as exc:
        raise TrajectoryError(str(exc)) from None


def _rows(path: Path, text: str, sep: str | None, n_min: int, n_max: int, layout: str,
          items: str = "poses") -> tuple[list[int], Array]:
    """The numbers of every data line (``#`` comments and blank lines skipped): line numbers and an
    ``(n, n_fields)`` array; raises ``TrajectoryError`` naming the line, field and value of a bad line."""
    lines: list[int] = []
    rows: list[list[float]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(sep)] if sep else line.split()
        if not n_min <= len(fields) <= n_max:
            want = str(n_min) if n_min == n_max else f"at least {n_min}"
            raise TrajectoryError(f"{path}:{lineno}: expected {want} numbers ({layout}), got {len(fields)}")
        try:
            vals = [float(f) for f in fields]
        except ValueError:
            bad = next(f for f in fields if not _is_number(f))
            raise TrajectoryError(f"{path}:{lineno}: {bad!r} is not a number ({layout})") from None
        if not all(np.isfinite(vals)):
            bad = next(f for f, v in zip(fields, vals, strict=True) if not np.isfinite(v))
            raise TrajectoryError(f"{path}:{lineno}: {bad!r} is not a finite number ({layout})")
        lines.append(lineno)
        rows.append(vals)
    if not rows:
        raise TrajectoryError(f"{str(path)!r} has no {items}")
    width = max(len(r) for r in rows)
    return lines, np.array([r + [0.0] * (width - len(r)) for r in rows], dtype=float)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _check_poses(path: Path, lines: list[int], xyz: Array, quat: Array | None = None,
                 rot: Array | None = None) -> None:
    """Positions within ``MAX_COORD_M`` and rotations within ``ROTATION_TOL`` of unit, naming the line."""
    far = np.flatnonzero(np.any(np.abs(xyz) > MAX_COORD_M, axis=1))
    if far.size:
        i = int(far[0])
        raise TrajectoryError(f"{path}:{lines[i]}: position {xyz[i].tolist()} is beyond {MAX_COORD_M:g} m")
    if quat is not None:
        norm = np.linalg.norm(quat, axis=1)
        bad = np.flatnonzero(np.abs(norm - 1.0) > ROTATION_TOL)
        if bad.size:
            i = int(bad[0])
            raise TrajectoryError(f"{path}:{lines[i]}: quaternion {quat[i].tolist()} has norm {norm[i]:.4g}, "
                                  "not 1: not a rotation")
    if rot is not None:
        err = np.abs(np.einsum("nji,njk->nik", rot, rot) - np.eye(3)).max(axis=(1, 2))
        bad = np.flatnonzero(err > ROTATION_TOL)
        if bad.size:
            i = int(bad[0])
            raise TrajectoryError(f"{path}:{lines[i]}: the 3 × 3 part of the pose is not a rotation "
                                  f"(|RᵀR − I| = {err[i]:.3g})")


def _validate(path: Path, fmt: str) -> list[int] | None:
    """Check a TUM, KITTI or EuRoC file line by line before evo reads it (evo names neither line nor value);
    the file line of each pose (None for KITTI, whose time stamps are in another file)."""
    text = _text(path, f"{fmt} trajectory")
    if fmt == "tum":
        lines, m = _rows(path, text, None, 8, 8, "t x y z qx qy qz qw")
        _check_poses(path, lines, m[:, 1:4], quat=m[:, 4:8])
    elif fmt == "kitti":
        lines, m = _rows(path, text, None, 12, 12, "row-major 3 × 4 [R|t]")
        pose = m.reshape(-1, 3, 4)
        _check_poses(path, lines, pose[:, :, 3], rot=pose[:, :, :3])
    elif fmt == "euroc":
        lines, m = _rows(path, text, ",", 8, 10_000, "timestamp [ns], p_x p_y p_z, q_w q_x q_y q_z, ...")
        _check_poses(path, lines, m[:, 1:4], quat=m[:, 4:8])
    return lines if fmt in ("tum", "euroc") else None


def _read_csv(path: Path) -> PoseTrajectory3D:
    text = _text(path, "csv trajectory")
    first = next((ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")), "")
    names = [f.strip() for f in first.split(",")]
    cols = {n.lower(): k for k, n in enumerate(names)}
    tkey = next((cols[k] for k in ("t", "time", "timestamp", "t_s") if k in cols), None)
    if tkey is None or not all(k in cols for k in ("x", "y", "z")):
        raise TrajectoryError(f"CSV {str(path)!r} needs a header with t (or time), x, y, z columns; got "
                              f"{tuple(names)}")
    body = text[text.index(first) + len(first):]
    n_head = text[: text.index(first)].count("\n") + 1
    lines, m = _rows(path, body, ",", len(names), len(names), ",".join(names))
    lines = [ln + n_head for ln in lines]
    xyz = m[:, [cols[k] for k in ("x", "y", "z")]]
    quat = m[:, [cols[k] for k in ("qw", "qx", "qy", "qz")]] if all(k in cols for k in ("qw", "qx", "qy", "qz")) \
        else None
    _check_poses(path, lines, xyz, quat=quat)
    if quat is None:
        quat = np.tile([1.0, 0.0, 0.0, 0.0], (xyz.shape[0], 1))
    check_timestamps(m[:, tkey], str(path), lines)
    return PoseTrajectory3D(positions_xyz=xyz, orientations_quat_wxyz=quat, timestamps=m[:, tkey].copy())


def _read_times(times: str | Path) -> Array:
    path = Path(times)
    _, m = _rows(path, _text(path, "KITTI time-stamps"), None, 1, 1, "one time stamp [s] a line", "time stamps")
    return m[:, 0]


def default_times_file(path: str | Path) -> Path | None:
    """The time-stamps file of a KITTI pose file: ``<stem>_times.txt`` beside it, else ``times.txt``."""
    path = Path(path)
    for cand in (path.with_name(f"{path.stem}_times.txt"), path.with_name("times.txt")):
        if cand.is_file():
            return cand
    return None


def drop_duplicate_stamps(traj: PoseTrajectory3D) -> PoseTrajectory3D:
    """The trajectory without poses whose time stamp repeats the previous one (the first is kept)."""
    keep = np.concatenate([[True], np.diff(traj.timestamps) != 0])
    if np.all(keep):
        return traj
    return PoseTrajectory3D(poses_se3=[p for p, k in zip(traj.poses_se3, keep, strict=True) if k],
                            timestamps=traj.timestamps[keep])


def read_trajectory(path: str | Path, fmt: str = "tum", times: str | Path | None = None,
                    drop_duplicates: bool = False) -> PoseTrajectory3D:
    """Read a trajectory file (see module docstring); ``times`` is the time-stamps file of a KITTI file
    (default: ``<stem>_times.txt`` beside it, else ``times.txt``). Repeated time stamps are an error unless
    ``drop_duplicates`` (then the first pose of each run is kept: TUM's fr2_desk ground truth, printed with
    0.1 ms resolution, repeats one stamp).

    Raises:
        TrajectoryError: unknown format, unreadable file, missing times, unsorted/duplicate time stamps.
    """
    path = Path(path)
    if fmt not in FORMATS:
        raise TrajectoryError(f"unknown format {fmt!r}: use one of {', '.join(FORMATS)}")
    if path.is_dir():
        raise TrajectoryError(f"cannot read trajectory {str(path)!r}: is a directory")
    if not path.is_file():
        try:
            path.open("rb").close()
            reason = "not a regular file"
        except OSError as exc:
            reason = "no such file" if isinstance(exc, FileNotFoundError) else (exc.strerror or str(exc))
        raise TrajectoryError(f"cannot read trajectory {str(path)!r}: {reason}")
    lines = _validate(path, fmt)
    try:
        if fmt == "tum":
            traj = file_interface.read_tum_trajectory_file(path)
        elif fmt == "euroc":
            traj = file_interface.read_euroc_csv_trajectory(path)
        elif fmt == "csv":
            traj = _read_csv(path)
        else:
            poses = file_interface.read_kitti_poses_file(path)
            times = times if times is not None else default_times_file(path)
            if times is None:
                raise TrajectoryError(f"KITTI file {str(path)!r} needs a time-stamps file (--times)")
            t = _read_times(times)
            if t.size != poses.num_poses:
                raise TrajectoryError(f"{str(times)!r} has {t.size} time stamps for {poses.num_poses} poses")
            check_timestamps(t, str(path))
            traj = PoseTrajectory3D(poses_se3=poses.poses_se3, timestamps=t)
    except TrajectoryError:
        raise
    except (OSError, ValueError, IndexError, file_interface.FileInterfaceException) as exc:
        raise TrajectoryError(f"cannot read {fmt} trajectory {str(path)!r}: {exc}") from None
    if drop_duplicates and np.all(np.diff(traj.timestamps) >= 0):
        traj = drop_duplicate_stamps(traj)
    check_timestamps(traj.timestamps, str(path), lines)
    return traj


@dataclass(frozen=True)
class ErrorSeries:
    """Per-axis position error of an aligned, associated pair.

    Attributes:
        t: time stamps of the associated pairs [s]; error: (n, 3) ``p_est − p_ref`` in the world frame [m];
        ape: evo's APE (translation) statistics (rmse, mean, median, std, min, max, sse) [m];
        n_pairs: number of associated poses; alignment: the alignment used.
    """

    t: Array
    error: Array
    ape: dict[str, float]
    n_pairs: int
    alignment: str

    def resample(self, rate_hz: float | None = None) -> tuple[Array, Array, float]:
        """``(t, error, rate)`` linearly interpolated on a uniform grid (default rate: 1/median Δt)."""
        dt = float(np.median(np.diff(self.t))) if rate_hz is None else 1.0 / rate_hz
        if not dt > 0:
            raise TrajectoryError("cannot resample: non-positive sampling interval")
        tu = self.t[0] + dt * np.arange(int(np.floor((self.t[-1] - self.t[0]) / dt)) + 1)
        eu = np.column_stack([np.interp(tu, self.t, self.error[:, i]) for i in range(3)])
        return tu, eu, 1.0 / dt

    def to_dict(self) -> dict[str, Any]:
        return {"n_pairs": self.n_pairs, "alignment": self.alignment, "ape": self.ape}


def error_series(est: PoseTrajectory3D, ref: PoseTrajectory3D, align: str = "se3",
                 max_diff_s: float = 0.01) -> ErrorSeries:
    """Associate ``est`` with ``ref``, align, and return the per-axis errors and APE statistics.

    Raises:
        TrajectoryError: bad alignment name, no overlap in time, too few associated poses.
    """
    if align not in ALIGNMENTS:
        raise TrajectoryError(f"unknown alignment {align!r}: use one of {', '.join(ALIGNMENTS)}")
    t0 = max(est.timestamps[0], ref.timestamps[0])
    t1 = min(est.timestamps[-1], ref.timestamps[-1])
    if t0 > t1:
        raise TrajectoryError(f"estimate ({est.timestamps[0]:.3f}–{est.timestamps[-1]:.3f} s) and ground truth "
                              f"({ref.timestamps[0]:.3f}–{ref.timestamps[-1]:.3f} s) do not overlap in time")
    try:
        ref_a, est_a = sync.associate_trajectories(ref, est, max_diff=max_diff_s)
    except sync.SyncException as exc:
        raise TrajectoryError(f"no estimate pose within {max_diff_s} s of a ground-truth pose: {exc}") from None
    if ref_a.num_poses < 3:
        raise TrajectoryError(f"only {ref_a.num_poses} poses associate within {max_diff_s} s: need at least 3")
    est_a = copy.deepcopy(est_a)
    try:
        if align == "se3":
            est_a.align(ref_a, correct_scale=False)
        elif align == "origin":
            est_a.align_origin(ref_a)
    except GeometryException as exc:
        raise TrajectoryError(f"cannot align the estimate with the ground truth ({align}): {exc}; the "
                              "positions span no plane (all equal or on a line)? try --align origin or none") from None
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref_a, est_a))
    stats = {k: float(v) for k, v in ape.get_all_statistics().items()}
    return ErrorSeries(t=np.asarray(ref_a.timestamps, dtype=float),
                       error=est_a.positions_xyz - ref_a.positions_xyz, ape=stats, n_pairs=int(ref_a.num_poses),
                       alignment=align)
