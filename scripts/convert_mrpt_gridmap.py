"""Convert an MRPT occupancy grid (``*.gridmap.gz``) into a ROS map_server map (PGM + YAML).

    python scripts/convert_mrpt_gridmap.py GRIDMAP.gz NAME [--out DIR]

Writes the map the way ROS's own tools would: MRPT's ``mrpt_bridge`` turns a cell's log-odds
``l`` (int8, MRPT's ``CLogOddsGridMapLUT``: p_free = 1 / (1 + exp(-l / 16)), in float32) into
an occupancy percent ``round((1 - p_free) * 100)``, and ROS 1 ``map_saver`` writes a trinary
image from it — 254 (free) at <= 25 %, 0 (occupied) at >= 65 %, 205 (unknown) between —
with ``occupied_thresh: 0.65`` and ``free_thresh: 0.196`` in the YAML. Image row 0 is the
map's top (MRPT's last row); the image is cut to its known pixels and a 1-pixel unknown
margin (the rest is unknown, which beexp's loader crops anyway), the origin moved to match.

It reads MRPT's serialisation of ``COccupancyGridMap2D`` version 3 with 8-bit cells (what
the datasets of Debian's ``mrpt-common`` hold): the class name, then version, bits per cell,
size_x, size_y (uint32), x_min, x_max, y_min, y_max, resolution (float32) and the cells row by
row from y_min; the options that follow are not needed. Anything else is refused in one
line. Used once, for ``src/beexp/data/maps/mrpt_uwb_hall`` (its README says where from).
"""

from __future__ import annotations

import argparse
import gzip
import struct
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_sample_map import DEFAULT_OUT, FREE, OCCUPIED, UNKNOWN, pgm_bytes  # noqa: E402

CLASS = b"COccupancyGridMap2D"
LOGODD_K = 16.0  # MRPT: integer log-odds per unit of log-odds


def read_gridmap(path: Path) -> tuple[np.ndarray, float, tuple[float, float]]:
    """(int8 cells (rows, cols) with row 0 at y_min, resolution m, (x_min, y_min))."""
    data = gzip.decompress(path.read_bytes())
    if not (data[0] == 0x80 | len(CLASS) and data[1 : 1 + len(CLASS)] == CLASS):
        raise SystemExit(f"{path}: not an MRPT COccupancyGridMap2D")
    at = 1 + len(CLASS)
    version, bits = data[at], data[at + 1]
    if (version, bits) != (3, 8):
        raise SystemExit(f"{path}: version {version} with {bits}-bit cells; this reads 3 with 8")
    size_x, size_y = struct.unpack_from("<II", data, at + 2)
    x_min, _, y_min, _, resolution = struct.unpack_from("<5f", data, at + 10)
    cells = np.frombuffer(data, np.int8, size_x * size_y, at + 30).reshape(size_y, size_x)
    return cells, float(resolution), (float(x_min), float(y_min))


def occupancy_percent(cells: np.ndarray) -> np.ndarray:
    """mrpt_bridge's percent: round((1 - p_free) * 100), p_free from MRPT's float32 table."""
    p_free = np.float32(1.0) / (
        np.float32(1.0) + np.exp(-cells.astype(np.float32) / np.float32(LOGODD_K))
    )
    return np.floor((np.float32(1.0) - p_free) * 100.0 + 0.5).astype(np.int64)


def trinary_image(cells: np.ndarray) -> np.ndarray:
    """map_saver's image (row 0 at the top): free <= 25 %, occupied >= 65 %, else unknown."""
    percent = occupancy_percent(cells)[::-1]
    image = np.full(percent.shape, UNKNOWN, np.uint8)
    image[percent <= 25] = FREE
    image[percent >= 65] = OCCUPIED
    return image


def crop_known(image: np.ndarray, x0: float, y0: float, resolution: float):
    """The image cut to its known pixels and a 1-pixel unknown margin, and the origin
    (bottom-left corner, metres) of what is left."""
    rows, cols = np.nonzero(image != UNKNOWN)
    top, bottom = max(rows.min() - 1, 0), min(rows.max() + 2, image.shape[0])
    left, right = max(cols.min() - 1, 0), min(cols.max() + 2, image.shape[1])
    origin = (x0 + left * resolution, y0 + (image.shape[0] - bottom) * resolution)
    return image[top:bottom, left:right], origin


def write(gridmap: Path, name: str, out: Path) -> list[Path]:
    cells, resolution, (x0, y0) = read_gridmap(gridmap)
    image, (x0, y0) = crop_known(trinary_image(cells), x0, y0, resolution)
    out.mkdir(parents=True, exist_ok=True)
    pgm, yaml = out / f"{name}.pgm", out / f"{name}.yaml"
    pgm.write_bytes(pgm_bytes(image, resolution, "convert_mrpt_gridmap.py"))
    yaml.write_text(
        f"image: {name}.pgm\n"
        f"resolution: {resolution:.6f}\n"
        f"origin: [{x0:.6f}, {y0:.6f}, 0.000000]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
    )
    return [pgm, yaml]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gridmap", type=Path)
    parser.add_argument("name")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    for path in write(args.gridmap, args.name, args.out):
        print(path)


if __name__ == "__main__":
    main()
