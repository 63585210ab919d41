"""3D scenes: the signed-distance primitives, obstacles built from them and from .npy masks,
conservation in a 3D scene with obstacles, and errors that name the key path."""

import textwrap

import numpy as np
import pytest

from reflow.scene import SceneError, build, parse_scene, sdf
from reflow.scene.build import stir_field
from reflow.scene.schema import Force

GRID_3D = "[grid]\nwidth = 20\nheight = 16\ndepth = 12\n"


def scene(text, tmp_path, grid=GRID_3D):
    return parse_scene(grid + textwrap.dedent(text), "my.toml", tmp_path)


def solid_of(text, tmp_path, grid=GRID_3D):
    sim = build(scene(text, tmp_path, grid))
    try:
        return sim.obstacles
    finally:
        sim.release()


def test_primitive_distances():
    p = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 5.0]])
    np.testing.assert_allclose(sdf.sphere(p, (0, 0, 0), 2.0), [3.0, -2.0, 3.0])
    np.testing.assert_allclose(sdf.box(p, (0, 0, 0), (2, 2, 2)), [np.sqrt(2**2 + 3**2), -1.0, 4.0])
    np.testing.assert_allclose(sdf.capsule(p, (0, 0, -1), (0, 0, 1), 1.0), [4.0, -1.0, 3.0])
    np.testing.assert_allclose(sdf.plane(p, (0, 0, 1), (0, 0, 2)), [-1.0, -1.0, 4.0])
    # a cylinder along z of radius 1 and length 4; a ring about z of radius 5 and tube 1
    np.testing.assert_allclose(sdf.cylinder(p, (0, 0, 0), 1.0, 4.0, 2), [4.0, -1.0, 3.0])
    np.testing.assert_allclose(sdf.torus(p, (0, 0, 0), 5.0, 1.0, 2), [-1.0, 4.0, np.hypot(5, 5) - 1])
    with pytest.raises(ValueError, match=r"axis = 3 is not allowed: 0, 1 or 2 \(x, y, z\)"):
        sdf.cylinder(p, (0, 0, 0), 1.0, 4.0, 3)
    # the same functions in 2D: a circle, a rectangle, a stadium, a half-plane
    q = np.array([[3.0, 4.0], [0.0, 0.5]])
    np.testing.assert_allclose(sdf.sphere(q, (0, 0), 1.0), [4.0, -0.5])
    np.testing.assert_allclose(sdf.box(q, (0, 0), (2, 4)), [np.hypot(2, 2), -1.0])
    np.testing.assert_allclose(sdf.capsule(q, (-1, 0), (1, 0), 0.5), [np.hypot(2, 4) - 0.5, 0.0])
    np.testing.assert_allclose(sdf.plane(q, (0, 1), (0, -1)), [-3.0, 0.5])
    np.testing.assert_allclose(sdf.plane(q, (0, 1), (0, -1e-300)), [-3.0, 0.5])  # a direction however short


@pytest.mark.parametrize(
    "shape,message",
    [
        (lambda c: sdf.sphere(c, (4, 4), float("nan")), "radius = nan is not allowed"),
        (lambda c: sdf.sphere(c, (1, 2, 3), 1.0), "centre = (1, 2, 3) is not allowed: expected 2 numbers"),
        (lambda c: sdf.box(c, (2, 2), (-1, 2)), "size = (-1, 2) is not allowed: sides are >= 0"),
        (lambda c: sdf.plane(c, (4, 4), (0, 0)), "normal = (0.0, 0.0) is not allowed: expected a direction"),
        (lambda c: sdf.capsule(c, (1, 1), (2, 2), -1.0), "radius = -1.0 is not allowed"),
        (lambda c: sdf.cylinder(c, (1, 1), 1.0, 2.0, 0), "cylinders and tori are 3D"),
    ],
)
def test_shapes_refuse_bad_sizes_and_positions(shape, message):
    with pytest.raises(ValueError) as error:
        shape(sdf.cell_centres((6, 8)))
    assert message in str(error.value)


def test_2d_rectangles_and_circles_keep_their_cells(tmp_path):
    """The 2D shapes go through the same primitives: a circle covers the cells whose centre it holds,
    edge included; a rectangle its sides' half-open spans, here 5 x 4 cells for sides 5 x 4 whose
    edges fall on cell centres."""
    grid = "[grid]\nwidth = 30\nheight = 20\n"
    solid = solid_of(
        "[[obstacles]]\nposition = [8, 6]\nsize = [5, 4]\n"
        "[[obstacles]]\nshape = 'circle'\nposition = [20.5, 12]\nradius = 4.5\n",
        tmp_path,
        grid,
    )
    ys, xs = np.mgrid[0:20, 0:30] + 0.5
    rectangle = (xs >= 5.5) & (xs < 10.5) & (ys >= 4) & (ys < 8)
    circle = (xs - 20.5) ** 2 + (ys - 12) ** 2 <= 4.5**2
    np.testing.assert_array_equal(solid, rectangle | circle)


def test_3d_obstacles_subtract_and_invert(tmp_path):
    zs, ys, xs = np.mgrid[0:12, 0:16, 0:20] + 0.5
    solid = solid_of(
        """
        [[obstacles]]
        shape = "box"
        position = [10, 8, 6]
        size = [8, 8, 8]
        [[obstacles.subtract]]
        shape = "sphere"
        position = [10, 8, 6]
        radius = 3
        """,
        tmp_path,
    )
    box = (np.abs(xs - 10) <= 4) & (np.abs(ys - 8) <= 4) & (np.abs(zs - 6) <= 4)
    ball = (xs - 10) ** 2 + (ys - 8) ** 2 + (zs - 6) ** 2 <= 9
    np.testing.assert_array_equal(solid, box & ~ball)
    tank = solid_of(
        "[[obstacles]]\nshape = 'cylinder'\nposition = [10, 8, 6]\nradius = 5\nlength = 14\ninvert = true\n", tmp_path
    )
    np.testing.assert_array_equal(tank, ~(((xs - 10) ** 2 + (zs - 6) ** 2 <= 25) & (np.abs(ys - 8) <= 7)))
    ring = solid_of(
        "[[obstacles]]\nshape = 'torus'\nposition = [10, 8, 6]\nradius = 4\ntube = 1.5\naxis = 'z'\n", tmp_path
    )
    assert ring[6, 8, 14] and not ring[6, 8, 10]  # on the ring, not in its hole


def test_fraction_units_scale_each_axis_and_the_plane_normal(tmp_path):
    # a plane through the grid's diagonal (in fractions) stays its diagonal on a non-cubic grid
    solid = solid_of(
        "[[obstacles]]\nshape = 'plane'\nposition = [0.5, 0.5, 0.5]\nnormal = [1, 1, 0]\n",
        tmp_path,
        "[grid]\nwidth = 40\nheight = 10\ndepth = 4\nunits = 'fraction'\n",
    )
    _, ys, xs = np.mgrid[0:4, 0:10, 0:40] + 0.5
    np.testing.assert_array_equal(solid, xs / 40 + ys / 10 <= 1.0)


@pytest.fixture
def masks(tmp_path):
    rng = np.random.default_rng(3)
    grid = rng.random((12, 16, 20)) < 0.2
    np.save(tmp_path / "grid.npy", grid)
    np.save(tmp_path / "ints.npy", grid.astype(np.uint8))
    np.save(tmp_path / "small.npy", np.ones((2, 3, 4), bool))
    np.save(tmp_path / "twos.npy", np.full((12, 16, 20), 2))
    np.save(tmp_path / "flat.npy", np.zeros((16, 20), bool))
    np.save(tmp_path / "objects.npy", np.array([None] * 3, dtype=object), allow_pickle=True)
    np.savez(tmp_path / "archive.npz", mask=grid)
    (tmp_path / "text.npy").write_text("0 1 0\n1 0 1\n")
    np.save(tmp_path / "damaged.npy", grid)  # its header's shape left unclosed: numpy's parser fails
    raw = (tmp_path / "damaged.npy").read_bytes()
    (tmp_path / "damaged.npy").write_bytes(raw.replace(b"20), }", b"20  }", 1))
    with open(tmp_path / "boasting.npy", "wb") as file:  # a header that claims 160 GB: refused, not allocated
        np.lib.format.write_array_header_1_0(file, {"descr": "|b1", "fortran_order": False, "shape": (4000,) * 3})
        file.write(bytes(100))
    return grid


def test_voxel_masks(tmp_path, masks):
    mask = "[[obstacles]]\nshape = 'mask'\nfile = '{}'\n"
    np.testing.assert_array_equal(solid_of(mask.format("grid.npy"), tmp_path), masks)
    np.testing.assert_array_equal(solid_of(mask.format("ints.npy"), tmp_path), masks)
    # placed with its first element at the cell (x, y, z) = (5, 4, 3), each element 2 cells a side
    placed = solid_of(mask.format("small.npy") + "position = [5, 4, 3]\nscale = 2\n", tmp_path)
    expected = np.zeros((12, 16, 20), bool)
    expected[3:7, 4:10, 5:13] = True
    np.testing.assert_array_equal(placed, expected)
    # subtract and invert apply to masks as to shapes
    hollow = solid_of(
        mask.format("small.npy") + "position = [5, 4, 3]\nscale = 2\ninvert = true\n"
        "[[obstacles.subtract]]\nshape = 'box'\nposition = [0, 0, 0]\nsize = [100, 100, 100]\n",
        tmp_path,
    )
    assert hollow.all()


@pytest.mark.parametrize(
    "keys,message",
    [
        (
            "file = 'small.npy'",
            (
                "small.npy' is not allowed: it holds an array of shape (2, 3, 4) and dtype bool; "
                "expected the grid's shape (12, 16, 20) (indexed [z, y, x]), or a position"
            ),
        ),
        (
            "file = 'small.npy'\nposition = [18, 0, 0]\nscale = 2",
            (
                "obstacles[0].position = [18.0, 0.0, 0.0] is not allowed: the mask ((4, 6, 8) at scale 2) "
                "placed at [z, y, x] = (0, 0, 18) reaches beyond the grid's shape (12, 16, 20)"
            ),
        ),
        ("file = 'twos.npy'", "twos.npy' is not allowed: it holds an array of shape (12, 16, 20) and dtype int64; "),
        ("file = 'flat.npy'", "expected a 3D boolean array indexed [z, y, x]"),
        ("file = 'objects.npy'", "objects.npy' is not allowed: cannot be read as a numpy .npy array"),
        ("file = 'damaged.npy'", "damaged.npy' is not allowed: cannot be read as a numpy .npy array"),
        ("file = 'archive.npz'", "not an .npz archive"),
        ("file = 'boasting.npy'", "truncated: its header says bool of shape (4000, 4000, 4000), 64000000000 bytes"),
        ("file = 'text.npy'", "text.npy' is not allowed: not a numpy .npy file (np.save writes one)"),
        ("file = 'missing.npy'", "no such .npy mask file"),
        ("file = 'grid.npy'\nposition = [1, 2]", "obstacles[0].position = [1, 2] is not allowed: expected 3 numbers"),
        (
            "file = 'small.npy'\nposition = [0, 0, 0]\nscale = 1000000",  # refused before it is enlarged
            (
                "obstacles[0].scale = 1000000 is not allowed: it holds an array of shape (2, 3, 4) and dtype bool "
                "((2000000, 3000000, 4000000) at scale 1000000), which does not fit the grid's shape (12, 16, 20)"
            ),
        ),
    ],
)
def test_bad_voxel_masks(tmp_path, masks, keys, message):
    with pytest.raises(SceneError) as error:
        solid_of(f"[[obstacles]]\nshape = 'mask'\n{keys}\n", tmp_path)
    assert str(error.value).startswith("my.toml: ") and message in str(error.value)


BAD_3D_SCENES = [
    (
        "[[sources]]\nposition = [4, 4]\nradius = 2\n",
        "sources[0].position = [4, 4] is not allowed: expected 3 numbers [x, y, z]: the scene is 3D (it has grid.depth)",
    ),
    (
        "[[fluid]]\nposition = [4, 4, 4]\nsize = [2, 2, 2]\nvelocity = [1, 0]\n",
        "fluid[0].velocity = [1, 0] is not allowed: expected 3 numbers [x, y, z]",
    ),
    (
        "[[obstacles]]\nposition = [4, 4, 4]\nsize = [2, 0, 2]\n",
        "obstacles[0].size = [2, 0, 2] is not allowed: every side",
    ),
    (
        "[[obstacles]]\nshape = 'cylinder'\nposition = [4, 4, 4]\nradius = 2\nlength = 3\naxis = 'w'\n",
        "obstacles[0].axis = 'w' is not allowed: choose one of 'x', 'y', 'z'",
    ),
    (
        "[[obstacles]]\nshape = 'torus'\nposition = [4, 4, 4]\nradius = 2\n",
        "obstacles[0].tube is missing: this key is required",
    ),
    (
        "[[obstacles]]\nshape = 'sphere'\nposition = [4, 4, 4]\nradius = 2\nlength = 3\n",
        "obstacles[0].shape = 'sphere' is not allowed: a sphere takes position, radius, not length",
    ),
    (
        "[[obstacles]]\nshape = 'plane'\nposition = [4, 4, 4]\nnormal = [0, 0, 0]\n",
        "obstacles[0].normal = [0, 0, 0] is not allowed: a normal must not be zero",
    ),
    (
        "[[obstacles]]\nposition = [4, 4, 4]\nsize = [2, 2, 2]\n[[obstacles.subtract]]\nshape = 'sphere'\nposition = [4, 4]\nradius = 1\n",
        "obstacles[0].subtract[0].position = [4, 4] is not allowed: expected 3 numbers",
    ),
    ("[[fluid]]\nshape = 'image'\nfile = 'a.png'\n", "fluid[0].shape = 'image' is not allowed: pictures are 2D only"),
    (
        "[params]\ngravity = [0, -0.01, 0, 1]\n",
        "params.gravity = [0, -0.01, 0, 1] is not allowed: expected 3 numbers (gx, gy, gz), or 2",
    ),
    (
        "[output.video]\nfile = 'a.mp4'\nmode = 'vorticity'\n",
        "output.video.mode = 'vorticity' is not allowed: choose one of 'colour', 'density', 'speed', 'pressure'",
    ),
    (
        "[[output.frames]]\nformat = 'vti'\nfolder = 'f'\nfields = ['mass', 'vorticity']\n",
        (
            "output.frames[0].fields[1] = 'vorticity' is not allowed: choose one of 'mass', 'velocity', 'colour', "
            "'position', 'density', 'pressure', 'speed', 'solid'"
        ),
    ),
    ("[grid]\nwidth = 4\nheight = 4\ndepth = 0\n", "grid.depth = 0 is not allowed"),
]


@pytest.mark.parametrize("text,message", BAD_3D_SCENES, ids=[m for _, m in BAD_3D_SCENES])
def test_3d_scene_errors_name_the_key_path(text, message, tmp_path):
    grid = "" if text.startswith("[grid]") else GRID_3D
    with pytest.raises(SceneError) as error:
        parse_scene(grid + text, "my.toml", tmp_path)
    assert str(error.value).startswith("my.toml: ") and message in str(error.value)


def test_2d_scenes_refuse_3d_shapes_and_vectors(tmp_path):
    grid = "[grid]\nwidth = 20\nheight = 16\n"
    with pytest.raises(
        SceneError, match=r"obstacles\[0\]\.shape = 'torus' is not allowed: a 3D shape \(give grid.depth\)"
    ):
        parse_scene(grid + "[[obstacles]]\nshape = 'torus'\n", "my.toml", tmp_path)
    with pytest.raises(SceneError, match=r"sinks\[0\]\.position = \[1, 2, 3\] .*the scene is 2D \(give grid.depth"):
        parse_scene(grid + "[[sinks]]\nposition = [1, 2, 3]\nradius = 2\n", "my.toml", tmp_path)


def test_size_must_match_the_scene(tmp_path):
    with pytest.raises(SceneError, match="size = 20x16 is not allowed: the scene is 3D, give WxHxD"):
        build(scene("", tmp_path), size=(20, 16))
    sim = build(scene("[params]\ngravity = [0.0, -0.01]\n", tmp_path), size=(10, 8, 6))
    assert sim.shape == (6, 8, 10) and sim.params.gravity == (0.0, -0.01, 0.0)


def test_3d_scene_with_obstacles_conserves_mass(tmp_path):
    np.save(tmp_path / "wall.npy", np.ones((12, 16, 1), bool))
    sim = build(
        scene(
            """
            [params]
            gravity = [0.0, -0.01, 0.002]
            [[fluid]]
            shape = "sphere"
            position = [6, 10, 6]
            radius = 4
            velocity = [0.3, 0.0, -0.1]
            colour = [0.2, 0.5, 1.0]
            [[sources]]
            position = [4, 4, 6]
            size = [2, 2, 2]
            velocity = [0.4, 0.1, 0.0]
            rate = 0.5
            [[sinks]]
            position = [17, 2, 6]
            radius = 2
            [[obstacles]]
            shape = "capsule"
            start = [11, 3, 2]
            end = [11, 12, 10]
            radius = 1.5
            [[obstacles]]
            shape = "mask"
            file = "wall.npy"
            position = [14, 0, 0]
            [[obstacles.subtract]]
            shape = "box"
            position = [14.5, 4, 6]
            size = [1, 4, 4]
            """,
            tmp_path,
        )
    )
    solid = sim.obstacles
    assert solid[:, :, 14].sum() == 12 * 16 - 4 * 4 and solid[:, :, 11].any()  # a wall with a window, a rod
    mass0 = sim.total_mass()
    sim.step(100)
    d = sim.diagnostics()
    assert d["injected"] > 0 and d["removed"] > 0
    assert abs(d["mass"] - (mass0 + d["injected"] - d["removed"])) <= 1e-5 * d["mass"]
    state = sim.read()
    assert not state["mass"][solid].any()
    assert state["mass"][:, :, 15:].sum() > 0  # fluid went through the window
    assert len(d["momentum"]) == 3


def test_3d_stir_is_divergence_free():
    field = stir_field(Force("stir", 0.01, 12.0, 5), (24, 24, 24), 1.0)
    assert field.shape == (24, 24, 24, 3) and np.isclose(np.abs(field).max(), 0.01)
    partials = [np.gradient(field[..., axis], axis=2 - axis)[1:-1, 1:-1, 1:-1] for axis in range(3)]
    # central differences (inside, where they are central) of a wave of 12 cells err by ~5%
    assert np.abs(sum(partials)).max() < 0.1 * max(np.abs(p).max() for p in partials)


@pytest.mark.parametrize("size", [(48, 32), (49, 33), (31, 31)])
def test_regions_that_tile_the_grid_fill_each_cell_once(size):
    """The built-in mixing scene's four quadrants, in fractions: at odd sides their edges fall on
    cell centres, which one quadrant alone takes."""
    from reflow.scene import build, resolve

    sim = build(resolve("mixing"), size=size)
    mass = sim.read()["mass"]
    np.testing.assert_array_equal(mass, np.full(mass.shape, sim.params.rest_mass, np.float32))


def test_a_fluid_velocity_the_storage_cannot_hold_is_named():
    from reflow.scene import SceneError, build, parse_scene

    text = (
        '[grid]\nwidth = 16\nheight = 12\n[params]\nstorage = "packed"\n[[fluid]]\nshape = "all"\nvelocity = [5, 0]\n'
    )
    with pytest.raises(SceneError, match=r"s.toml: fluid\[0\].velocity = \[5.0, 0.0\] is not allowed: .* \[-1, 1\]"):
        build(parse_scene(text, "s.toml"))


def test_a_stir_is_smooth_in_any_units_and_a_too_fine_one_is_warned_of():
    from reflow.scene import build, parse_scene

    grid = "[grid]\nwidth = 64\nheight = 48\n[force]\nkind = 'stir'\n"
    field = build(parse_scene(grid, "s.toml")).force_field  # cells; the default: half of 48 cells
    along_x = np.corrcoef(field[:, :-1, 0].ravel(), field[:, 1:, 0].ravel())[0, 1]
    assert along_x > 0.9
    with pytest.warns(UserWarning, match=r"s.toml: force.wavelength = 2.0 is 2 cells: a stir of fewer than 4"):
        build(parse_scene(grid + "wavelength = 2.0\n", "s.toml"))
