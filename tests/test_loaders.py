"""Tests of beexp.sim.maps.loaders: ROS map_server maps (trinary,
scale and raw modes, negate, resampling, cropping to the known area) and bare images (RGBA,
gray, palette, 1-bit) load to the expected ground truth, and every bad file or value is a
one-line MapError naming it. Every map file is written here into ``tmp_path`` with Pillow;
nothing outside the repo is read. Pixel convention of the hand-made ROS maps (negate 0): 254
free, 0 occupied, 205 unknown.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from PIL import Image

from beexp.errors import MapError
from beexp.sim import maps

F, X, U = 254, 0, 205  # free, occupied (X), unknown pixel values


# ----------------------------------------------------------------------------- helpers


def write_image(path, pixels):
    """Write ``pixels`` (uint8, (H, W) gray or (H, W, 4) RGBA) to ``path``; .pgm is binary P5."""
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(path)
    return path


def write_ros_map(tmp_path, pixels, name="map", **keys):
    """Write ``name``.pgm and a ROS map YAML naming it; ``keys`` override or add YAML keys."""
    write_image(tmp_path / f"{name}.pgm", pixels)
    meta = {
        "image": f"{name}.pgm",
        "resolution": 0.1,
        "origin": [-1.0, -2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        **keys,
    }
    meta = {key: value for key, value in meta.items() if value is not None}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(meta))
    return path


def padded(inner):
    """``inner`` (rows of 0/1) with the 1-cell occupied border the loaders add, as bool."""
    return np.pad(np.array(inner, dtype=bool), 1, constant_values=True)


# ----------------------------------------------------------------------------- loaders

PIXELS = [
    [U, U, U, U, U, U, U],
    [U, F, F, F, F, X, U],
    [U, F, X, F, F, F, U],
    [U, F, F, U, F, F, U],
    [U, U, U, U, U, U, U],
    [U, U, U, U, U, U, U],
]
EXPECTED = padded([[0, 0, 0, 0, 1], [0, 1, 0, 0, 0], [0, 0, 1, 0, 0]])  # crop, unknown = occ


def test_ros_map_trinary_exact(tmp_path):
    path = write_ros_map(tmp_path, PIXELS)
    assert (tmp_path / "map.pgm").read_bytes().startswith(b"P5")
    np.testing.assert_array_equal(maps.load_ros_map(path), EXPECTED)
    np.testing.assert_array_equal(maps.load_ros_map(str(path), resolution_m=0.1), EXPECTED)
    np.testing.assert_array_equal(maps.load_map(path), EXPECTED)


def test_ros_map_negate(tmp_path):
    path = write_ros_map(tmp_path, 255 - np.array(PIXELS), negate=1)
    np.testing.assert_array_equal(maps.load_ros_map(path), EXPECTED)


def test_ros_map_scale_counts_occupancy_over_one_half_as_occupied(tmp_path):
    # p = (255 - v) / 255: v=100 -> p=0.61, ratio 0.91 -> occupied; v=180 -> p=0.29, ratio
    # 0.22 -> free; v=205 -> ratio ~0 -> free (scale mode has no unknown without alpha).
    pixels = [[F, 100, F], [180, X, U], [F, F, F]]
    path = write_ros_map(tmp_path, pixels, mode="scale")
    expected = padded([[0, 1, 0], [0, 1, 0], [0, 0, 0]])
    np.testing.assert_array_equal(maps.load_ros_map(path), expected)
    trinary = maps.load_ros_map(write_ros_map(tmp_path, pixels, name="tri"))
    np.testing.assert_array_equal(trinary, padded([[0, 1, 0], [1, 1, 1], [0, 0, 0]]))


def test_ros_map_raw_reads_percent_and_unknown_above_100(tmp_path):
    # occupancy v/100 vs the midpoint (0.196 + 0.65) / 2 = 0.42; v > 100 is unknown (cropped)
    pixels = [[255, 255, 255, 255], [255, 0, 30, 255], [255, 60, 100, 255], [255, 0, 200, 255]]
    path = write_ros_map(tmp_path, pixels, mode="raw", negate=1)  # negate ignored in raw
    np.testing.assert_array_equal(maps.load_ros_map(path), padded([[0, 0], [1, 1], [0, 1]]))


def test_ros_map_at_005_is_resampled_to_01_keeping_a_thin_wall(tmp_path):
    pixels = np.full((10, 12), F)
    pixels[:, 5] = X  # 1-pixel wall
    pixels[7, 2] = X
    path = write_ros_map(tmp_path, pixels, resolution=0.05)
    grid = maps.load_ros_map(path, resolution_m=0.1)
    inner = np.zeros((5, 6), dtype=bool)
    inner[:, 2] = True
    inner[3, 1] = True
    np.testing.assert_array_equal(grid, padded(inner))
    assert maps.load_ros_map(path, resolution_m=0.05).shape == (12, 14)


def test_unknown_inside_counts_as_occupied_and_outside_is_cropped(tmp_path):
    pixels = np.full((20, 30), U)
    pixels[5:9, 10:15] = F
    pixels[6, 12] = U
    grid = maps.load_ros_map(write_ros_map(tmp_path, pixels))
    assert grid.shape == (6, 7)
    inner = np.zeros((4, 5), dtype=bool)
    inner[1, 2] = True
    np.testing.assert_array_equal(grid, padded(inner))


def test_image_map_png_rgba_with_transparent_unknown(tmp_path):
    rgba = np.zeros((4, 5, 4), dtype=np.uint8)
    rgba[...] = (254, 254, 254, 0)  # transparent white: unknown
    rgba[1:3, 1:4] = (254, 254, 254, 255)  # opaque white: free
    rgba[1, 3] = (0, 0, 0, 255)  # black: occupied
    rgba[2, 1] = (255, 255, 0, 255)  # yellow, gray mean 170, p = 0.33: unknown
    rgba[2, 2, 3] = 0  # transparent inside: unknown
    path = write_image(tmp_path / "m.png", rgba)
    expected = padded([[0, 0, 1], [1, 1, 0]])
    np.testing.assert_array_equal(maps.load_image_map(path, 0.1), expected)
    np.testing.assert_array_equal(maps.load_map(path), expected)


def test_image_map_gray_alpha_palette_and_1bit(tmp_path):
    gray = np.array([[F, F, X], [F, F, F], [X, F, F]], dtype=np.uint8)
    expected = padded(gray == X)
    la = np.dstack([gray, np.full_like(gray, 255)])
    for name, image in [
        ("la.png", Image.fromarray(la)),
        ("p.png", Image.fromarray(gray, mode="L").convert("P")),
        ("bit.png", Image.fromarray(gray, mode="L").convert("1")),
    ]:
        image.save(tmp_path / name)
        np.testing.assert_array_equal(maps.load_image_map(tmp_path / name, 0.1), expected)


def test_image_map_negate_thresholds_and_resolution(tmp_path):
    # negate: p = v / 255, so 10 is free and 100 (p = 0.39) is in-between: unknown by default
    path = write_image(tmp_path / "m.pgm", [[10, 10, 10, 10], [10, 10, 10, 100]])
    grid = maps.load_image_map(path, 0.1, negate=True)
    np.testing.assert_array_equal(grid, padded([[0, 0, 0, 0], [0, 0, 0, 1]]))
    coarse = maps.load_image_map(path, 0.05, resolution_m=0.1, negate=True)
    np.testing.assert_array_equal(coarse, padded([[0, 1]]))
    loose = maps.load_image_map(path, 0.1, negate=True, occupied_thresh=0.9, free_thresh=0.5)
    np.testing.assert_array_equal(loose, padded(np.zeros((2, 4))))


def test_ros_map_absolute_image_path_and_yml_suffix(tmp_path):
    write_image(tmp_path / "abs.pgm", PIXELS)
    path = tmp_path / "sub" / "m.yml"
    path.parent.mkdir()
    meta = {"image": str(tmp_path / "abs.pgm"), "resolution": 0.1}
    path.write_text(yaml.safe_dump({**meta, "occupied_thresh": 0.65, "free_thresh": 0.196}))
    np.testing.assert_array_equal(maps.load_map(path), EXPECTED)


# ----------------------------------------------------------------------------- loader errors


def yaml_error(tmp_path, **keys):
    return lambda: maps.load_ros_map(write_ros_map(tmp_path, PIXELS, **keys))


def yaml_text(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return lambda: maps.load_ros_map(path)


ERROR_CASES = {
    "missing yaml": (lambda t: lambda: maps.load_ros_map(t / "nope.yaml"), "nope.yaml"),
    "unparsable yaml": (lambda t: yaml_text(t, "image: [unclosed\n  x: {"), "bad.yaml"),
    "yaml not a mapping": (lambda t: yaml_text(t, "- a\n- b\n"), "list"),
    "no image key": (lambda t: yaml_error(t, image=None), "image"),
    "no resolution key": (lambda t: yaml_error(t, resolution=None), "resolution"),
    "no occupied_thresh": (lambda t: yaml_error(t, occupied_thresh=None), "occupied_thresh"),
    "no free_thresh": (lambda t: yaml_error(t, free_thresh=None), "free_thresh"),
    "resolution zero": (lambda t: yaml_error(t, resolution=0), "resolution 0"),
    "resolution negative": (lambda t: yaml_error(t, resolution=-0.05), "-0.05"),
    "resolution text": (lambda t: yaml_error(t, resolution="fine"), "'fine'"),
    "occupied_thresh > 1": (lambda t: yaml_error(t, occupied_thresh=1.5), "1.5"),
    "free_thresh < 0": (lambda t: yaml_error(t, free_thresh=-0.1), "-0.1"),
    "free >= occupied": (lambda t: yaml_error(t, free_thresh=0.7), "0.7"),
    "negate 2": (lambda t: yaml_error(t, negate=2), "negate 2"),
    "negate text": (lambda t: yaml_error(t, negate="yes"), "'yes'"),
    "mode unknown": (lambda t: yaml_error(t, mode="foo"), "'foo'"),
    "image missing": (lambda t: yaml_error(t, image="gone.pgm"), "gone.pgm"),
    "image empty name": (lambda t: yaml_error(t, image=""), "''"),
    "image garbage": (
        lambda t: (
            (t / "junk.pgm").write_bytes(b"not an image\x00\xff"),
            yaml_error(t, image="junk.pgm"),
        )[1],
        "junk.pgm",
    ),
    "image no free cell": (
        lambda t: lambda: maps.load_ros_map(write_ros_map(t, np.full((4, 4), X), name="full")),
        "full.pgm",
    ),
    "image 16-bit": (
        lambda t: (
            Image.fromarray(np.zeros((3, 3), np.uint16)).save(t / "deep.png"),
            lambda: maps.load_image_map(t / "deep.png", 0.1),
        )[1],
        "I;16",
    ),
    "bare image missing": (lambda t: lambda: maps.load_image_map(t / "x.png", 0.1), "x.png"),
    "bare image resolution": (
        lambda t: lambda: maps.load_image_map(write_image(t / "a.png", PIXELS), -1),
        "image_resolution_m -1",
    ),
    "bare image negate": (
        lambda t: lambda: maps.load_image_map(write_image(t / "a.png", PIXELS), 0.1, negate=3),
        "negate 3",
    ),
    "target resolution": (
        lambda t: lambda: maps.load_map(write_ros_map(t, PIXELS), 0),
        "resolution_m 0",
    ),
    "suffix": (lambda t: lambda: maps.load_map(t / "map.jpg"), "'.jpg'"),
}


@pytest.mark.parametrize("case", ERROR_CASES)
def test_loader_errors_are_one_line_map_errors_naming_the_value(tmp_path, case):
    make, named = ERROR_CASES[case]
    with pytest.raises(MapError) as info:
        make(tmp_path)()
    message = str(info.value)
    assert "\n" not in message and named in message, message


def test_unreadable_image_error_chains_the_pillow_error(tmp_path):
    (tmp_path / "junk.png").write_bytes(b"\x89PNG garbage")
    with pytest.raises(MapError) as info:
        maps.load_image_map(tmp_path / "junk.png", 0.1)
    assert isinstance(info.value.__cause__, OSError)


def test_load_map_names_allowed_suffixes(tmp_path):
    with pytest.raises(MapError, match=r"\.yaml, \.yml, \.png, \.pgm"):
        maps.load_map(tmp_path / "map.bmp")
