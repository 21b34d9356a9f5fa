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

Bad input (unreadable, empty, truncated or binary files, an image above ``MAX_IMAGE_PIXELS`` by its header,
unknown or empty dictionary, malformed, inconsistent or impossible intrinsics naming the field (``FOCAL_PX``,
``MAX_DISTORTION``), a size without intrinsics or outside ``MIN_MARKER_SIZE_M`` .. ``MAX_MARKER_SIZE_M``) prints
one line ``uavgnc: error: ...`` on stderr and exits with code 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from struct import error as struct_error
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import typer
import yaml
from rich.console import Console
from rich.table import Table

from uavgnc.cli.errors import InputError, fail, one_line
from uavgnc.core.detections import MarkerDetection, QrDetection
from uavgnc.core.text_files import TextFileError, number_of_text, read_text

if TYPE_CHECKING:
    from uavgnc.perception.camera import PinholeCamera

# OpenCV and the detectors are imported inside the functions that use them, so that the command line starts
# fast (issue 13).


#: The largest image ``detect`` decodes [pixels] (a BGR copy is 3 bytes a pixel: 240 MB), checked on the size in
#: the file's header before decoding.
MAX_IMAGE_PIXELS = 80_000_000
#: The marker sides ``--marker-size`` accepts [m] (0.1 mm to 1 km; beyond them PnP under- or overflows).
MIN_MARKER_SIZE_M, MAX_MARKER_SIZE_M = 1e-4, 1000.0


def _header_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from the image header (Pillow reads only the header), or None where Pillow does not know
    the format (OpenCV's own decoder limit then applies). Pillow refuses sizes above twice its own bomb limit."""
    import io
    import warnings

    from PIL import Image, UnidentifiedImageError

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Pillow's DecompressionBombWarning: we check the size ourselves
        try:
            with Image.open(io.BytesIO(data)) as im:
                return int(im.size[0]), int(im.size[1])
        except Image.DecompressionBombError:
            return (2 * Image.MAX_IMAGE_PIXELS + 1, 1)
        except (UnidentifiedImageError, OSError, ValueError, SyntaxError, struct_error):
            return None


# Signatures of the formats whose decoders (libpng, libjpeg, libtiff, libwebp) print complaints on stderr:
# a file that starts like one of them but that Pillow cannot even open is not handed to OpenCV.
_PRINTING_DECODERS = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"II*\x00", b"MM\x00*", b"RIFF")


def _pillow_decode_error(data: bytes) -> str | None:
    """Why Pillow cannot decode the whole image (a corrupt or truncated file), or None."""
    import io
    import warnings

    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            with Image.open(io.BytesIO(data)) as im:
                im.load()
            with Image.open(io.BytesIO(data)) as im:
                im.verify()  # chunk checksums (PNG), which libpng would complain about on stderr
        except (OSError, ValueError, SyntaxError, struct_error, Image.DecompressionBombError, EOFError) as exc:
            return one_line(str(exc))[:160] or type(exc).__name__
    end = data.rfind(b"IEND")
    if data.startswith(_PRINTING_DECODERS[0]) and data[end + 4:end + 8] != b"\xaeB`\x82":
        return "IEND chunk checksum"  # Pillow's verify stops before it
    return None


def read_image(path: Path) -> np.ndarray:
    """BGR image of a file (any format OpenCV decodes); refuses images above ``MAX_IMAGE_PIXELS`` from their
    header, before decoding."""
    import cv2

    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read image {str(path)!r}: {exc.strerror or exc}") from None
    if not data:
        raise InputError(f"cannot decode image {str(path)!r}: the file is empty")
    size = _header_size(data)
    if size is not None and size[0] * size[1] > MAX_IMAGE_PIXELS:
        shown = f"is {size[0]} × {size[1]} px" if size[1] > 1 else f"has more than {size[0] - 1:,} pixels"
        raise InputError(f"image {str(path)!r} {shown} by its header: detect decodes at most {MAX_IMAGE_PIXELS:,} "
                         "pixels")
    if size is not None and min(size) < 1:
        raise InputError(f"image {str(path)!r} is {size[0]} × {size[1]} px: no pixels")
    if size is None and data.startswith(_PRINTING_DECODERS):
        raise InputError(f"cannot decode image {str(path)!r} (corrupt header)")
    if size is not None:
        why = _pillow_decode_error(data)
        if why is not None:  # refused here, before OpenCV's decoders print their own complaints on stderr
            raise InputError(f"cannot decode image {str(path)!r} (truncated or corrupt: {why})")
    old = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # its warnings would add stderr lines
    try:
        image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    except cv2.error:
        image = None
    finally:
        cv2.utils.logging.setLogLevel(old)
    if image is None:
        raise InputError(f"cannot decode image {str(path)!r} (not an image format OpenCV reads, or truncated)")
    if image.shape[0] * image.shape[1] > MAX_IMAGE_PIXELS:
        raise InputError(f"image {str(path)!r} is {image.shape[1]} × {image.shape[0]} px: detect decodes at most "
                         f"{MAX_IMAGE_PIXELS:,} pixels")
    return image


#: Focal lengths an intrinsics file may give [px], and the largest |distortion coefficient| (beyond them the
#: pose solver's arithmetic fails).
FOCAL_PX = (1.0, 1e6)
MAX_DISTORTION = 1e4


def _check_lens(path: Path, camera: PinholeCamera) -> PinholeCamera:
    for key in ("fx", "fy"):
        v = getattr(camera, key)
        if not FOCAL_PX[0] <= v <= FOCAL_PX[1]:
            raise InputError(f"{_where(path)}: {key} = {v:g} px is outside [{FOCAL_PX[0]:g}, {FOCAL_PX[1]:g}] px")
    for key in ("k1", "k2", "p1", "p2", "k3"):
        v = getattr(camera, key)
        if abs(v) > MAX_DISTORTION:
            raise InputError(f"{_where(path)}: distortion {key} = {v:g} is beyond ±{MAX_DISTORTION:g}")
    return camera


def _where(path: Path) -> str:
    return f"intrinsics {str(path)!r}"


def _as_number(value: Any) -> Any:
    """A number written as text (YAML 1.1 reads ``5e2`` as a string) as a float; anything else unchanged."""
    return number_of_text(value)
    return value


def _int_field(path: Path, key: str, value: Any) -> int:
    """A positive whole number of pixels (``640`` or ``640.0``, not ``640.7``, ``true`` or ``[640]``)."""
    value = _as_number(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{_where(path)}: {key} must be a whole number of pixels, got {value!r}")
    if not (math.isfinite(value) and value == int(value) and 0 < value <= 1_000_000):
        raise InputError(f"{_where(path)}: {key} must be a whole number of pixels in 1..1000000, got {value!r}")
    return int(value)


def _float_field(path: Path, key: str, value: Any) -> float:
    value = _as_number(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{_where(path)}: {key} must be a number, got {value!r}")
    return float(value)


def _numbers(path: Path, key: str, value: Any, sizes: tuple[int, ...]) -> list[float]:
    """A list of ``sizes`` numbers (a ROS ``{data: [...]}`` mapping allowed)."""
    if isinstance(value, dict):
        if "data" not in value:
            raise InputError(f"{_where(path)}: {key} has no data list")
        value = value["data"]
    if not isinstance(value, (list, tuple)):
        raise InputError(f"{_where(path)}: {key} must be a list of numbers, got {value!r}")
    nums = [_float_field(path, f"{key}[{i}]", v) for i, v in enumerate(value)]
    if len(nums) not in sizes:
        raise InputError(f"{_where(path)}: {key} must have {' or '.join(map(str, sizes))} numbers, got {len(nums)}")
    return nums


def _camera(path: Path, make: Any) -> PinholeCamera:
    try:
        camera = make()
    except ValueError as exc:
        raise InputError(f"inconsistent intrinsics in {str(path)!r}: {exc}") from None
    return _check_lens(path, camera)


def _opencv_yaml(path: Path, text: str) -> PinholeCamera:
    import cv2


    try:
        fs = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except (cv2.error, SystemError) as exc:  # a parse error: cv2 raises SystemError around its cv2.error
        cause = exc.__cause__ if isinstance(exc, SystemError) and exc.__cause__ is not None else exc
        detail = one_line(str(cause)).split("error: ")[-1][:200]
        raise InputError(f"{_where(path)} is not a valid OpenCV YAML file: {detail}") from None
    try:
        return _opencv_nodes(path, fs)
    except cv2.error as exc:  # a node of the wrong kind (a string or a mapping where a matrix belongs)
        detail = one_line(str(exc)).split("error: ")[-1][:200]
        raise InputError(f"{_where(path)}: malformed OpenCV calibration field: {detail}") from None
    finally:
        fs.release()


def _opencv_nodes(path: Path, fs: Any) -> PinholeCamera:
    from uavgnc.perception.camera import PinholeCamera

    nodes = {k: fs.getNode(k) for k in ("camera_matrix", "distortion_coefficients", "image_width", "image_height")}
    if nodes["camera_matrix"].empty():
        raise InputError(f"{_where(path)}: OpenCV calibration file has no camera_matrix")
    K = nodes["camera_matrix"].mat()
    D = None if nodes["distortion_coefficients"].empty() else nodes["distortion_coefficients"].mat()
    size = {}
    for key in ("image_width", "image_height"):
        node = nodes[key]
        if node.empty():
            raise InputError(f"{_where(path)}: OpenCV calibration file needs {key}")
        if not (node.isInt() or node.isReal()):
            raise InputError(f"{_where(path)}: {key} must be a whole number of pixels, got {node.string()!r}")
        size[key] = _int_field(path, key, node.real())
    if K is None or np.asarray(K).size != 9:
        raise InputError(f"{_where(path)}: camera_matrix must be a 3 × 3 !!opencv-matrix")
    if D is not None and np.asarray(D).size not in (0, 4, 5):
        raise InputError(f"{_where(path)}: distortion_coefficients must have 4 or 5 numbers, got {np.asarray(D).size}")
    return _camera(path, lambda: PinholeCamera.from_matrix(size["image_width"], size["image_height"], K,
                                                           () if D is None else D))


def load_intrinsics(path: Path) -> PinholeCamera:
    """Camera of an intrinsics file (see the module docstring for the three accepted layouts)."""
    from uavgnc.perception.camera import PinholeCamera

    try:
        text = read_text(path, "intrinsics file")
    except TextFileError as exc:
        raise InputError(str(exc)) from None
    if text.lstrip().startswith("%YAML"):
        return _opencv_yaml(path, text)
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError(f"intrinsics {str(path)!r} is not YAML/JSON: {str(exc).splitlines()[0]}") from None
    if not isinstance(doc, dict):
        raise InputError(f"intrinsics {str(path)!r} must be a mapping")
    if "camera_matrix" in doc:
        missing = [k for k in ("image_width", "image_height") if k not in doc]
        if missing:
            raise InputError(f"intrinsics {str(path)!r} lacks {', '.join(missing)}")
        width = _int_field(path, "image_width", doc["image_width"])
        height = _int_field(path, "image_height", doc["image_height"])
        K = _numbers(path, "camera_matrix", doc["camera_matrix"], (9,))
        D = _numbers(path, "distortion_coefficients", doc.get("distortion_coefficients") or [], (0, 4, 5))
        return _camera(path, lambda: PinholeCamera.from_matrix(width, height, K, D))
    missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy") if k not in doc]
    if missing:
        raise InputError(f"intrinsics {str(path)!r} lacks {', '.join(missing)}")
    width, height = _int_field(path, "width", doc["width"]), _int_field(path, "height", doc["height"])
    f = {k: _float_field(path, k, doc[k]) for k in ("fx", "fy", "cx", "cy")}
    d = _numbers(path, "distortion", doc.get("distortion") or [], (0, 4, 5))
    d += [0.0] * (5 - len(d))
    return _camera(path, lambda: PinholeCamera(width, height, f["fx"], f["fy"], f["cx"], f["cy"], *d))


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
            if marker_size is not None and not MIN_MARKER_SIZE_M <= marker_size <= MAX_MARKER_SIZE_M:
                raise InputError(f"--marker-size must be between {MIN_MARKER_SIZE_M:g} and {MAX_MARKER_SIZE_M:g} m, "
                                 f"got {marker_size:g}")
            if dictionary is not None and not dictionary.strip():
                raise InputError("--dictionary is empty: give a dictionary name such as DICT_4X4_50")
            want_markers = dictionary is not None or not qr
            name = resolve_dictionary(dictionary or "DICT_4X4_50") if want_markers else None
            camera = load_intrinsics(intrinsics) if intrinsics is not None else None
            img = read_image(image)
            if camera is not None and img.shape[:2] != (camera.height, camera.width):
                raise InputError(f"image {str(image)!r} is {img.shape[1]}×{img.shape[0]} px but the intrinsics are "
                                 f"for {camera.width}×{camera.height} ({str(intrinsics)!r})")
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
