"""The ``uavgnc detect`` command: fiducial markers and QR codes in one image, with poses.

``uavgnc detect IMAGE [--dictionary NAME] [--marker-size M --intrinsics FILE] [--qr] [--json]``

- ``--dictionary``: OpenCV's dictionary name with or without ``DICT_``, any case (``DICT_APRILTAG_36h11``,
  ``4x4_50``, ``aruco_original``); default ``DICT_4X4_50``. ``--qr`` looks for QR codes instead, or as well
  when ``--dictionary`` is also given.
- ``--marker-size``: marker side (QR: symbol side without the quiet zone) [m]; needs ``--intrinsics``.
- ``--intrinsics``: a YAML or JSON file, one of
  (a) ``{width, height, fx, fy, cx, cy, distortion: [k1, k2, p1, p2, k3]}`` (distortion optional, [px]);
  (b) OpenCV's calibration YAML (``%YAML:1.0`` with ``image_width``, ``image_height``, ``camera_matrix`` and
  ``distortion_coefficients`` as ``!!opencv-matrix``), as ``cv2.FileStorage`` writes it;
  (c) a ROS ``camera_calibration`` YAML (``image_width``, ``image_height``, ``camera_matrix: {data}``,
  ``distortion_coefficients: {data}``).
- ``--json``: one object ``{"detections": [{"type", "id", "corners": [[x, y] × 4], "pose"?}, ...]}``; ``id``
  is the marker id, or the decoded text of a QR code; ``pose`` = ``{position [m], orientation_wxyz,
  covariance (6 × 6), reprojection_error_px}`` of the marker in the camera optical frame.

Bad input (unreadable image, unknown dictionary, inconsistent intrinsics, a size without intrinsics) prints
one line ``uavgnc: error: ...`` on stderr and exits with code 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import typer
import yaml
from rich.console import Console
from rich.table import Table

from uavgnc.cli.errors import InputError, fail
from uavgnc.core.detections import MarkerDetection, QrDetection

if TYPE_CHECKING:
    from uavgnc.perception.camera import PinholeCamera

# OpenCV and the detectors are imported inside the functions that use them, so that the command line starts
# fast (issue 13).


def read_image(path: Path) -> np.ndarray:
    """BGR image of a file (any format OpenCV decodes)."""
    import cv2

    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read image {str(path)!r}: {exc.strerror or exc}") from None
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR) if data else None
    if image is None:
        raise InputError(f"cannot decode image {str(path)!r} (not an image format OpenCV reads)")
    return image


def _opencv_yaml(text: str) -> PinholeCamera:
    import cv2

    from uavgnc.perception.camera import PinholeCamera

    fs = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    try:
        K = fs.getNode("camera_matrix").mat()
        D = fs.getNode("distortion_coefficients").mat()
        width, height = fs.getNode("image_width").real(), fs.getNode("image_height").real()
    finally:
        fs.release()
    if K is None:
        raise InputError("OpenCV calibration file has no camera_matrix")
    if not (width > 0 and height > 0):
        raise InputError("OpenCV calibration file needs image_width and image_height")
    return PinholeCamera.from_matrix(int(width), int(height), K, () if D is None else D)


def load_intrinsics(path: Path) -> PinholeCamera:
    """Camera of an intrinsics file (see the module docstring for the three accepted layouts)."""
    import cv2

    from uavgnc.perception.camera import PinholeCamera

    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read intrinsics {str(path)!r}: {exc}") from None
    try:
        if text.lstrip().startswith("%YAML"):
            return _opencv_yaml(text)
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise InputError(f"intrinsics {str(path)!r} is not YAML/JSON: {str(exc).splitlines()[0]}") from None
        if not isinstance(doc, dict):
            raise InputError(f"intrinsics {str(path)!r} must be a mapping")
        if "camera_matrix" in doc:
            K = doc["camera_matrix"]["data"] if isinstance(doc["camera_matrix"], dict) else doc["camera_matrix"]
            dist = doc.get("distortion_coefficients", ())
            D = dist["data"] if isinstance(dist, dict) else dist
            return PinholeCamera.from_matrix(int(doc["image_width"]), int(doc["image_height"]), K, D)
        missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy") if k not in doc]
        if missing:
            raise InputError(f"intrinsics {str(path)!r} lacks {', '.join(missing)}")
        d = [float(v) for v in doc.get("distortion", None) or ()]
        if len(d) not in (0, 4, 5):
            raise InputError(f"intrinsics distortion must have 4 or 5 coefficients, got {len(d)}")
        d += [0.0] * (5 - len(d))
        return PinholeCamera(int(doc["width"]), int(doc["height"]), float(doc["fx"]), float(doc["fy"]),
                             float(doc["cx"]), float(doc["cy"]), *d)
    except InputError:
        raise
    except (ValueError, TypeError, KeyError, cv2.error) as exc:
        raise InputError(f"inconsistent intrinsics in {str(path)!r}: {str(exc).strip(chr(39))}") from None


def _pose_dict(det: MarkerDetection | QrDetection) -> dict[str, Any] | None:
    if det.pose is None:
        return None
    out: dict[str, Any] = det.pose.to_dict()
    out["reprojection_error_px"] = det.reprojection_error_px
    return out


def detection_dicts(detections: list[MarkerDetection | QrDetection]) -> list[dict[str, Any]]:
    """The JSON form of detections."""
    out = []
    for det in detections:
        item: dict[str, Any]
        if isinstance(det, QrDetection):
            item = {"type": "qr", "id": det.text}
        else:
            item = {"type": "marker", "id": det.marker_id, "dictionary": det.dictionary}
        item["corners"] = np.round(det.corners, 4).tolist()
        if (pose := _pose_dict(det)) is not None:
            item["pose"] = pose
        out.append(item)
    return out


def _table(detections: list[MarkerDetection | QrDetection], image: Path) -> Table:
    table = Table(title=f"uavgnc detect {image.name}: {len(detections)} found", show_header=True)
    with_pose = any(d.pose is not None for d in detections)
    for col in ("type", "id", "corners [px]") + (("position [m]", "σ position [m]", "reproj. [px]") if with_pose
                                                 else ()):
        table.add_column(col)
    for det, item in zip(detections, detection_dicts(detections), strict=True):
        row = [item["type"], str(item["id"]), " ".join(f"({x:.1f},{y:.1f})" for x, y in det.corners)]
        if with_pose:
            row += ["", "", ""]
            if det.pose is not None:
                row[3] = " ".join(f"{v:+.3f}" for v in det.pose.position)
                row[4] = " ".join(f"{math.sqrt(v):.3f}" for v in np.diag(det.pose.covariance)[:3])
                row[5] = f"{det.reprojection_error_px:.2f}"
        table.add_row(*row)
    return table


def register(app: typer.Typer) -> None:
    """Add the ``detect`` command to ``app``."""

    @app.command()
    def detect(
        image: Annotated[Path, typer.Argument(help="image file (PNG, JPEG, ...)")],
        dictionary: Annotated[str | None, typer.Option(help="marker dictionary, e.g. DICT_APRILTAG_36h11, 4x4_50 "
                                                            "(default DICT_4X4_50)")] = None,
        marker_size: Annotated[float | None, typer.Option(help="marker (or QR symbol) side [m]; needs "
                                                               "--intrinsics")] = None,
        intrinsics: Annotated[Path | None, typer.Option(help="camera intrinsics YAML/JSON (or OpenCV "
                                                             "calibration YAML)")] = None,
        qr: Annotated[bool, typer.Option("--qr", help="detect and decode QR codes")] = False,
        as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
    ) -> None:
        """Detect fiducial markers (ArUco / AprilTag) or QR codes in IMAGE, with poses given intrinsics."""
        from uavgnc.perception.markers import MarkerDetector, resolve_dictionary
        from uavgnc.perception.qr import QrDetector

        try:
            if marker_size is not None and intrinsics is None:
                raise InputError("--marker-size needs --intrinsics FILE to compute poses")
            if marker_size is not None and not (math.isfinite(marker_size) and marker_size > 0):
                raise InputError(f"--marker-size must be a positive length in metres, got {marker_size}")
            want_markers = dictionary is not None or not qr
            name = resolve_dictionary(dictionary or "DICT_4X4_50") if want_markers else None
            camera = load_intrinsics(intrinsics) if intrinsics is not None else None
            img = read_image(image)
            if camera is not None and img.shape[:2] != (camera.height, camera.width):
                raise InputError(f"image is {img.shape[1]}×{img.shape[0]} px but the intrinsics are for "
                                 f"{camera.width}×{camera.height}")
        except (InputError, ValueError) as exc:
            raise fail(str(exc)) from None
        found: list[MarkerDetection | QrDetection] = []
        if name is not None:
            found.extend(MarkerDetector(name).detect(img, camera, marker_size))
        if qr:
            found.extend(QrDetector().detect(img, camera, marker_size))
        if as_json:
            sys.stdout.write(json.dumps({"detections": detection_dicts(found)}) + "\n")
            return
        Console().print(_table(found, image))
