"""Ground-truth maps (thesis §5.1, Fig. 5.1): synthetic office/classroom layouts and map loaders.

A ground truth is an ``np.ndarray`` of dtype bool and shape ``(rows, cols)``, indexed
``(row, col)`` with row 0 at the top (image order), True = occupied. A cell is ``resolution_m``
metres, 0.1 m by default: 100 x 100 cells is the thesis' 10 m x 10 m office.

Generators take all randomness from the ``np.random.Generator`` they are given and re-draw until
the map passes :func:`layout_problems`: axis-aligned walls with no diagonal-only contact (rays
cannot slip through), the free space eroded by one cell (3x3) is ONE 8-connected component that,
with its 8-neighbours, covers >= 90 % of the free cells, and 0.55 <= free fraction <= 0.85.

Loaders read ROS ``map_server`` maps (YAML + PGM/PNG) and bare images with map_server's pixel
semantics. Unknown cells of a real map count as occupied ground truth (DESIGN §2); the map is
cropped to its known area, resampled to ``resolution_m`` (:func:`resample`) and closed with a
1-cell occupied border. A map path ``pkg://PACKAGE/PATH`` names a file inside an installed
package (:func:`resolve_map_path`), e.g. ``pkg://beexp/data/maps/sample_office.yaml``, the
sample office shipped in the wheel.

| module | job |
| --- | --- |
| :mod:`~beexp.sim.maps.checks` | a ground truth's validity, main free component, problems |
| :mod:`~beexp.sim.maps.generators` | the office and classroom generators, the fixed offices |
| :mod:`~beexp.sim.maps.resample` | a ground truth at another cell size |
| :mod:`~beexp.sim.maps.loaders` | ROS map_server maps, bare images, ``pkg://`` paths |
"""

from beexp.sim.maps.checks import (
    layout_problems,
    main_free_component,
    validate_ground_truth,
)
from beexp.sim.maps.generators import (
    FIXED_OFFICES,
    FURNISHED,
    LAYOUTS,
    OPEN,
    OfficeStyle,
    fixed_office,
    generate,
    generate_classroom,
    generate_office,
)
from beexp.sim.maps.loaders import (
    MAP_SUFFIXES,
    MODES,
    PACKAGE_SCHEME,
    REQUIRED_YAML_KEYS,
    load_image_map,
    load_map,
    load_ros_map,
    resolve_map_path,
)
from beexp.sim.maps.resample import (
    resample,
)

__all__ = [
    "FIXED_OFFICES",
    "FURNISHED",
    "LAYOUTS",
    "MAP_SUFFIXES",
    "MODES",
    "OPEN",
    "OfficeStyle",
    "PACKAGE_SCHEME",
    "REQUIRED_YAML_KEYS",
    "fixed_office",
    "generate",
    "generate_classroom",
    "generate_office",
    "layout_problems",
    "load_image_map",
    "load_map",
    "load_ros_map",
    "main_free_component",
    "resample",
    "resolve_map_path",
    "validate_ground_truth",
]
