"""Write the large generated floor shipped in ``src/beexp/data/maps/`` (``env=ros_floor``).

    python scripts/make_floor_map.py                 # rewrites src/beexp/data/maps/
    python scripts/make_floor_map.py --out /tmp/map  # anywhere else

A 30 m x 30 m office floor, 300 x 300 pixels at 0.1 m: beexp's own office generator
(:func:`beexp.sim.maps.generators.generate`) with a fixed seed, written as a ROS map_server
map in the sample map's format (``make_sample_map.py``). No outside data: the map is ours,
under the project's MIT licence. It is *generated*, not a real building: the large map for
checking that policies and budgets work beyond the thesis' 10 m x 10 m.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_sample_map import FREE, OCCUPIED, pgm_bytes, write_main, yaml_text  # noqa: E402

from beexp.sim.maps.generators import generate  # noqa: E402

NAME = "generated_floor"
RESOLUTION_M = 0.1
CELLS = (300, 300)
SEED = 2026


def floor_image() -> np.ndarray:
    occupied = generate("office", np.random.default_rng(SEED), CELLS)
    return np.where(occupied, OCCUPIED, FREE).astype(np.uint8)


def write(out: Path) -> list[Path]:
    """Write ``generated_floor.pgm`` and ``generated_floor.yaml`` into ``out``; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    pgm, yaml = out / f"{NAME}.pgm", out / f"{NAME}.yaml"
    pgm.write_bytes(pgm_bytes(floor_image(), RESOLUTION_M, Path(__file__).name))
    yaml.write_text(yaml_text(NAME, RESOLUTION_M), encoding="utf-8")
    return [pgm, yaml]


def main(argv=None) -> None:
    write_main(write, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    main()
