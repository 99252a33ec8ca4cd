"""ROS map_server maps and bare images as ground truths, and package map paths."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np

from beexp.errors import MapError
from beexp.sim import budget
from beexp.sim.maps.checks import checked_number, one_line, validate_ground_truth
from beexp.sim.maps.resample import resample

MODES = ("trinary", "scale", "raw")
MAP_SUFFIXES = (".yaml", ".yml", ".png", ".pgm")
REQUIRED_YAML_KEYS = ("image", "resolution", "occupied_thresh", "free_thresh")
PACKAGE_SCHEME = "pkg://"  # pkg://beexp/data/maps/sample_office.yaml: a file of a package


def resolve_map_path(path) -> Path:
    """The file a map path names: ``pkg://PACKAGE/PATH`` is PATH inside the installed
    PACKAGE (``importlib.resources``, so it works from a wheel as from a checkout); any other
    path is returned as a :class:`~pathlib.Path`.

    A config can so name a shipped map (``env=ros_sample``) and its run id stays the same on
    every machine, which an absolute path would not.

    Raises:
        MapError: a ``pkg://`` path whose package is not installed or that names no file in it.
    """
    text = str(path)
    if not text.startswith(PACKAGE_SCHEME):
        return Path(path)
    package, _, inner = text[len(PACKAGE_SCHEME) :].partition("/")
    try:
        root = resources.files(package)
    except (ImportError, TypeError, ValueError):
        raise MapError(f"map path '{text}': no installed package {package!r}") from None
    if not inner:
        raise MapError(f"map path '{text}': need pkg://PACKAGE/PATH to a file")
    return Path(str(root.joinpath(*inner.split("/"))))


def load_map(path, resolution_m: float = 0.1) -> np.ndarray:
    """Load a map file by suffix: .yaml/.yml with :func:`load_ros_map`; .png/.pgm with
    :func:`load_image_map` at one pixel per cell (``image_resolution_m = resolution_m``).
    ``path`` may be ``pkg://PACKAGE/PATH`` (:func:`resolve_map_path`).

    Raises:
        MapError: another suffix, or whatever the loader raises.
    """
    path = resolve_map_path(path)
    suffix = Path(path).suffix.lower()
    if suffix in (".yaml", ".yml"):
        return load_ros_map(path, resolution_m)
    if suffix in (".png", ".pgm"):
        return load_image_map(path, resolution_m, resolution_m)
    raise MapError(f"map file '{path}' has suffix {suffix!r}: allowed {', '.join(MAP_SUFFIXES)}")


def load_ros_map(yaml_path, resolution_m: float = 0.1) -> np.ndarray:
    """Load a ROS ``map_server`` map (YAML + image) as a ground truth at ``resolution_m``.

    YAML keys: ``image`` (relative to the YAML's folder, or absolute), ``resolution`` (m per
    pixel), ``occupied_thresh``, ``free_thresh``; optional ``negate`` (0/1, default 0) and
    ``mode`` (default trinary); ``origin`` and others are ignored. Modes, with the gray value v
    and p as in :func:`load_image_map`:

    - ``trinary``: occupied if p > occupied_thresh, free if p < free_thresh, else unknown.
    - ``scale``: as trinary, but in-between pixels are known with occupancy
      (p - free_thresh) / (occupied_thresh - free_thresh); we count them occupied when that
      is >= 0.5, i.e. when p >= (free_thresh + occupied_thresh) / 2.
    - ``raw``: v is the occupancy in percent: v > 100 is unknown, else p = v / 100 is classified
      as in ``scale``. As in ROS 2's nav2_map_server, negate and alpha do not apply.

    Returns:
        bool array, True = occupied: cropped to the known pixels, unknown = occupied, resampled
        to ``resolution_m``, with a 1-cell occupied border. Rows stay in image order (row 0 at
        the top), not flipped as in a ROS OccupancyGrid.

    Raises:
        MapError: missing or unparsable YAML, a missing or bad key, a missing or unreadable
            image, or no free pixel.
    """
    import yaml  # only the loaders need it

    path = resolve_map_path(yaml_path)
    if not path.is_file():
        raise MapError(f"map YAML '{path}' does not exist")
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise MapError(f"map YAML '{path}' does not parse: {one_line(exc)}") from exc
    if not isinstance(meta, dict):
        raise MapError(f"map YAML '{path}' holds a {type(meta).__name__}, need a mapping of keys")
    missing = [key for key in REQUIRED_YAML_KEYS if key not in meta]
    if missing:
        raise MapError(
            f"map YAML '{path}' lacks {', '.join(missing)}: need {', '.join(REQUIRED_YAML_KEYS)}"
        )
    where = f" in '{path}'"
    image = meta["image"]
    if not isinstance(image, str) or not image.strip():
        raise MapError(f"image {image!r}{where}: need an image file name")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    if not image_path.is_file():
        raise MapError(f"map image '{image}' named in '{path}' does not exist")
    mode, negate = meta.get("mode", "trinary"), meta.get("negate", 0)
    if mode not in MODES:
        raise MapError(f"mode {mode!r}{where}: allowed {', '.join(MODES)}")
    if isinstance(negate, bool) or negate not in (0, 1):
        raise MapError(f"negate {negate!r}{where}: allowed 0, 1")
    image_resolution_m = checked_number(meta["resolution"], "resolution", where)
    thresholds = (meta["occupied_thresh"], meta["free_thresh"])
    return _load_image(
        image_path, image_resolution_m, resolution_m, bool(negate), thresholds, mode, where
    )


def load_image_map(
    path,
    image_resolution_m: float,
    resolution_m: float = 0.1,
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> np.ndarray:
    """Load a bare PNG/PGM occupancy image with ROS map_server ``trinary`` semantics.

    The gray value v (0-255) is the mean of the color channels (8-bit gray, gray+alpha, RGB,
    RGBA, palette or 1-bit images); p = (255 - v) / 255, or v / 255 when ``negate``. Occupied if
    p > occupied_thresh, free if p < free_thresh, else unknown; a fully transparent pixel
    (alpha 0) is unknown. The defaults read ROS' 254 free / 0 occupied / 205 unknown.

    Args:
        path: .png or .pgm file.
        image_resolution_m: metres per pixel, > 0.
        resolution_m: metres per output cell, > 0.
        negate: True if dark pixels are free.
        occupied_thresh, free_thresh: in [0, 1], free_thresh < occupied_thresh.

    Returns:
        bool array, True = occupied: cropped to the known pixels, unknown = occupied, resampled
        to ``resolution_m``, with a 1-cell occupied border.
    """
    if not isinstance(negate, bool | int | np.bool_) or negate not in (0, 1):
        raise MapError(f"negate {negate!r}: allowed False, True")
    path = resolve_map_path(path)
    if not path.is_file():
        raise MapError(f"map image '{path}' does not exist")
    image_resolution_m = checked_number(image_resolution_m, "image_resolution_m")
    thresholds = (occupied_thresh, free_thresh)
    return _load_image(
        path, image_resolution_m, resolution_m, bool(negate), thresholds, "trinary", ""
    )


def _load_image(path, image_res, res, negate, thresholds, mode, where) -> np.ndarray:
    """Classify pixels (see :func:`load_ros_map`), crop, resample, pad and validate."""
    res = checked_number(res, "resolution_m")
    occ_th = checked_number(thresholds[0], "occupied_thresh", where, unit=True)
    free_th = checked_number(thresholds[1], "free_thresh", where, unit=True)
    if free_th >= occ_th:
        raise MapError(
            f"free_thresh {thresholds[1]!r} >= occupied_thresh {thresholds[0]!r}{where}: "
            "need free_thresh < occupied_thresh"
        )
    gray, alpha = _read_gray(path, lambda size: _check_memory(path, size, image_res, res))
    if mode == "raw":
        known, occupied = gray <= 100, gray / 100 >= 0.5 * (free_th + occ_th)
    else:
        p = gray / 255 if negate else (255 - gray) / 255
        if mode == "scale":
            known, occupied = np.ones(p.shape, dtype=bool), p >= 0.5 * (free_th + occ_th)
        else:
            occupied = p > occ_th
            known = occupied | (p < free_th)
        if alpha is not None:
            known &= alpha > 0
    free = known & ~occupied
    if not free.any():
        raise MapError(f"map image '{path}'{where} has no free pixel after thresholding")
    rows, cols = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
    crop = ~free[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]  # unknown counts as occupied
    return validate_ground_truth(np.pad(resample(crop, image_res, res), 1, constant_values=True))


def _loaded_shape(size: tuple[int, int], image_res: float, res: float) -> tuple[int, int]:
    """(rows, cols) of the ground truth of an image of ``size`` (width, height) pixels at
    ``image_res`` m per pixel, resampled to ``res`` m cells with its 1-cell border, when no
    unknown margin is cropped (the most it can have: :func:`beexp.sim.maps.resample`)."""
    width, height = size
    ratio = image_res / res
    return tuple(max(1, math.ceil(n * ratio - 1e-9)) + 2 for n in (height, width))


def _check_memory(path, size, image_res: float, res: float) -> None:
    """Refuse (MapError) an image whose loading, or an env on whose cells, would need more
    memory than :func:`beexp.sim.budget.memory_limit` allows; checked from the image's header,
    before its pixels are decoded."""
    rows, cols = _loaded_shape(size, image_res, res)
    budget.check(
        budget.map_file_estimate(size[0] * size[1], rows * cols),
        f"map '{path}' ({size[0]} x {size[1]} pixels at {image_res} m, up to {rows} x {cols} "
        f"cells at resolution_m={res})",
        "crop the image to the known area or use a coarser resolution_m",
        MapError,
    )


def _read_gray(path: Path, check_size=None) -> tuple[np.ndarray, np.ndarray | None]:
    """Gray value (H, W) float64 in [0, 255], the mean of the color channels; alpha or None.
    ``check_size`` is called with the image's (width, height) before its pixels are read."""
    from PIL import Image  # only the loaders need it

    try:
        with Image.open(path) as img:
            if check_size is not None:
                check_size(img.size)
            img.load()
            if img.mode in ("P", "PA"):
                img = img.convert(
                    "RGBA" if "A" in img.mode or "transparency" in img.info else "RGB"
                )
            elif img.mode in ("1", "CMYK", "YCbCr", "RGBX"):
                img = img.convert("L" if img.mode == "1" else "RGB")
            mode, data = img.mode, np.asarray(img, dtype=np.float64)
    except MapError:
        raise  # too large (check_size)
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise MapError(f"map image '{path}' is unreadable: {one_line(exc)}") from exc
    if mode not in ("L", "LA", "RGB", "RGBA"):
        raise MapError(
            f"map image '{path}' has pixel mode {mode!r}: allowed 8-bit L, LA, RGB, RGBA, P, 1"
        )
    if data.ndim == 2:
        return data, None
    if mode in ("LA", "RGBA"):
        return data[..., :-1].mean(axis=2), data[..., -1]
    return data.mean(axis=2), None
