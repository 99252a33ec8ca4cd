"""Draw the sample ROS map_server map shipped in ``src/beexp/data/maps/`` (``env=ros_sample``).

    python scripts/make_sample_map.py                 # rewrites src/beexp/data/maps/
    python scripts/make_sample_map.py --out /tmp/map  # anywhere else

A 12 m x 9 m office floor at 0.05 m per pixel (240 x 180 pixels), drawn from the rectangles
below and nothing else (no randomness, no outside data): the same bytes on every machine, so
the map is ours and under the project's MIT licence. Every coordinate is a multiple of 0.1 m,
so each 0.1 m wall is exactly one cell at the simulator's default 0.1 m resolution.

Pixels follow ROS ``map_saver`` (trinary, negate 0): 254 free, 0 occupied, 205 unknown.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

RESOLUTION_M = 0.05
WIDTH_M, HEIGHT_M = 12.0, 9.0
FREE, OCCUPIED, UNKNOWN = 254, 0, 205
NAME = "sample_office"
DEFAULT_OUT = Path(__file__).resolve().parents[1] / "src" / "beexp" / "data" / "maps"

# (x0, x1, y0, y1) in metres, x to the right, y down from the top-left corner of the image.
WALLS = [
    (0.0, 12.0, 0.0, 0.1),  # outer walls
    (0.0, 12.0, 8.9, 9.0),
    (0.0, 0.1, 0.0, 9.0),
    (11.9, 12.0, 0.0, 9.0),
    (0.0, 12.0, 3.6, 3.7),  # corridor (y 3.7-5.3, 1.6 m wide), north wall
    (0.0, 12.0, 5.3, 5.4),  # corridor, south wall
    (4.0, 4.1, 0.0, 3.7),  # between the three north offices
    (8.0, 8.1, 0.0, 3.7),
    (5.0, 5.1, 5.3, 9.0),  # meeting room | kitchen | lab
    (8.5, 8.6, 5.3, 9.0),
]
# Door openings (free) cut through the walls: 1.0 m wide, the robot is 0.3 m across.
DOORS = [
    (1.5, 2.5, 3.6, 3.7),  # office 1
    (5.5, 6.5, 3.6, 3.7),  # office 2
    (9.5, 10.5, 3.6, 3.7),  # office 3
    (8.0, 8.1, 1.4, 2.4),  # office 2 <-> office 3
    (2.0, 3.0, 5.3, 5.4),  # meeting room
    (6.3, 7.3, 5.3, 5.4),  # kitchen
    (9.6, 10.6, 5.3, 5.4),  # lab
]
# Furniture (occupied), at least 0.7 m from other obstacles or against a wall.
FURNITURE = [
    (0.1, 1.5, 0.1, 0.8),  # desks against the north wall
    (4.1, 5.5, 0.1, 0.8),
    (10.5, 11.9, 0.1, 0.8),
    (1.5, 3.5, 6.6, 7.6),  # meeting table
    (5.1, 8.5, 8.3, 8.9),  # kitchen counter
    (10.3, 11.9, 8.1, 8.9),  # lab bench
]
# Never mapped (unknown): a shaft in the lab; the loader counts unknown as occupied.
UNKNOWN_AREAS = [(9.4, 10.0, 6.4, 7.0)]


def _pixels(rect) -> tuple[slice, slice]:
    x0, x1, y0, y1 = (round(v / RESOLUTION_M) for v in rect)
    return slice(y0, y1), slice(x0, x1)


def office_image() -> np.ndarray:
    """The map image: uint8 (180, 240), row 0 at the top."""
    rows, cols = round(HEIGHT_M / RESOLUTION_M), round(WIDTH_M / RESOLUTION_M)
    image = np.full((rows, cols), FREE, dtype=np.uint8)
    for rects, value in ((WALLS, OCCUPIED), (DOORS, FREE), (FURNITURE, OCCUPIED)):
        for rect in rects:
            image[_pixels(rect)] = value
    for rect in UNKNOWN_AREAS:
        image[_pixels(rect)] = UNKNOWN
    return image


def pgm_bytes(
    image: np.ndarray, resolution_m: float = RESOLUTION_M, script: str = "make_sample_map.py"
) -> bytes:
    """Binary PGM (P5) as ROS map_saver writes it."""
    rows, cols = image.shape
    header = f"P5\n# CREATOR: beexp scripts/{script} {resolution_m:.3f} m/pix\n"
    return header.encode() + f"{cols} {rows}\n255\n".encode() + image.tobytes()


def yaml_text(name: str = NAME, resolution_m: float = RESOLUTION_M) -> str:
    """The map_server YAML (origin: the bottom-left pixel at (0, 0), no rotation)."""
    return (
        f"image: {name}.pgm\n"
        f"resolution: {resolution_m:.6f}\n"
        "origin: [0.000000, 0.000000, 0.000000]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
    )


def write(out: Path) -> list[Path]:
    """Write ``sample_office.pgm`` and ``sample_office.yaml`` into ``out``; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    pgm, yaml = out / f"{NAME}.pgm", out / f"{NAME}.yaml"
    pgm.write_bytes(pgm_bytes(office_image()))
    yaml.write_text(yaml_text(), encoding="utf-8")
    return [pgm, yaml]


def write_main(writer, description: str, argv=None) -> None:
    """A map script's command line: ``--out`` (default the shipped maps' folder), then
    ``writer(out)`` and each file it wrote, with its size."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    for path in writer(parser.parse_args(argv).out):
        print(f"{path} ({path.stat().st_size} bytes)")


def main(argv=None) -> None:
    write_main(write, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    main()
