"""Scene files: every built-in runs, every kind of error names the file and the key,
and no malformed file crashes or hangs the parser."""

import random
import textwrap

import numpy as np
import pytest
from PIL import Image

from reflow.scene import SceneError, build, builtin_scenes, load_scene, parse_scene, resolve
from reflow.scene.schema import MAX_SCENE_BYTES

MINIMAL = "[grid]\nwidth = 32\nheight = 24\n"


@pytest.mark.parametrize("name", sorted(builtin_scenes()))
def test_builtin_scene_parses_and_runs(name):
    scene = resolve(name)
    if scene.dimensions == 2:
        assert scene.steps > 0 and scene.outputs.video is not None
        sim = build(scene, size=(64, 48))
    else:  # no video of 3D scenes yet: their frames are for ParaView
        assert scene.steps > 0 and scene.outputs.frames and scene.outputs.diagnostics is not None
        sim = build(scene, size=(24, 20, 16))
    mass0 = sim.total_mass()
    sim.step(20)
    d = sim.diagnostics()
    assert np.isfinite(d["mass"]) and d["mass"] > 0
    assert abs(d["mass"] - (mass0 + d["injected"] - d["removed"])) <= 1e-5 * max(d["mass"], 1.0)


BAD_SCENES = [
    ("", "a scene needs a [grid] table"),
    ("[grid]\nwidth = 32\n", "grid.height is missing: this key is required"),
    ("[grid]\nwidth = 0\nheight = 8\n", "grid.width = 0 is not allowed: must be an integer in [1,"),
    ("[grid]\nwidth = 32.5\nheight = 8\n", "grid.width = 32.5 is not allowed"),
    ("[grid]\nwidht = 32\nheight = 8\n", "did you mean 'width'?"),
    (MINIMAL + "[grid2]\n", "unknown key at the top level; did you mean 'grid'?"),
    (
        MINIMAL + "[params]\nviscosty = 0.1\n",
        "params.viscosty = 0.1 is not allowed: unknown key in [params]; did you mean 'viscosity'?",
    ),
    (MINIMAL + "[params]\nviscosity = 10.0\n", "params.viscosity = 10.0 is not allowed: must lie in [0,"),
    (
        MINIMAL + "[params]\ngravity = [0, 'down']\n",
        "params.gravity[1] = 'down' is not allowed: expected a real number",
    ),
    (
        MINIMAL + "[[sources]]\nposition = [4, 4]\nradius = 2\n[[sources]]\nposition = [8, 8]\nradius = -1\n",
        "sources[1].radius = -1 is not allowed: must lie in (0,",
    ),
    (
        MINIMAL + "[[sources]]\nposition = [4, 4]\nradius = 2\nradious = 3\n",
        "sources[0].radious = 3 is not allowed: unknown key in [sources[0]]; did you mean 'radius'?",
    ),
    (
        MINIMAL + "[[sources]]\nposition = [4, 4]\nradius = 2\nsize = [1, 1]\n",
        "sources[0].radius = 2.0 is not allowed: give exactly one of",
    ),
    (
        MINIMAL + "[[sources]]\nposition = [4, 4]\nradius = 2\nrate = 1\ndensity = 1\n",
        "sources[0].rate = 1.0 is not allowed: give either",
    ),
    (
        MINIMAL + "[[sources]]\nposition = [4]\nradius = 2\n",
        "sources[0].position = [4] is not allowed: expected 2 numbers",
    ),
    (MINIMAL + "[[sinks]]\nradius = 2\n", "sinks[0].position is missing: this key is required"),
    ("sources = 3\n" + MINIMAL, "sources = 3 is not allowed: expected an array of tables, written [[sources]]"),
    (MINIMAL + "[[fluid]]\nshape = 'blob'\n", "fluid[0].shape = 'blob' is not allowed: choose one of"),
    (
        MINIMAL + "[[fluid]]\nshape = 'circle'\nposition = [4, 4]\nsize = [2, 2]\n",
        "fluid[0].shape = 'circle' is not allowed: a circle takes position, radius, not size",
    ),
    (MINIMAL + "[[fluid]]\nshape = 'image'\nfile = 'missing.png'\n", "fluid[0].file"),
    (MINIMAL + "[[obstacles]]\nshape = 'image'\nfile = 'x.png'\n", "no such image file"),
    (MINIMAL + "[force]\nkind = 'stir'\nstrength = -1\n", "force.strength = -1 is not allowed"),
    (
        MINIMAL + "[output.video]\nfile = 'a.mp4'\nmode = 'xray'\n",
        "output.video.mode = 'xray' is not allowed: choose one of",
    ),
    (MINIMAL + "[output.video]\nfile = 'a.avi'\n", "output.video.file = 'a.avi' is not allowed: expected a .mp4"),
    (MINIMAL + "[output.checkpoints]\nfolder = 'c'\nevery = 0\n", "output.checkpoints.every = 0 is not allowed"),
    (
        MINIMAL + "[[output.frames]]\nformat = 'npz'\nfolder = 'f'\nfields = ['mass', 'heat']\n",
        "output.frames[0].fields[1] = 'heat'",
    ),
    (
        MINIMAL + "[[output.frames]]\nformat = 'npz'\nfolder = 'f'\nfields = ['mass', 'mass']\n",
        "output.frames[0].fields = ['mass', 'mass'] is not allowed: name each one once",
    ),
    (
        MINIMAL + "[output.video]\nfile = 'v.gif'\nfps = 60\n",
        "output.video.fps = 60 is not allowed: a GIF's frame times are whole hundredths of a second: at most 50",
    ),
    (
        MINIMAL + "[output.diagnostics]\nfile = 'd.csv'\ntolerance = 0\n",
        "output.diagnostics.tolerance = 0 is not allowed: must lie in (0, 1]",
    ),
    (MINIMAL + "[run]\nsteps = -5\n", "run.steps = -5 is not allowed"),
    (MINIMAL + "[grid\n", "not valid TOML"),
    ("[grid]\nwidth = 1" + "0" * 4300 + "\nheight = 8\n", "not a scene: an integer in it has more than 4300 digits"),
    (
        MINIMAL + "[[sources]]\nposition = [4, 4]\nradius = 2\ndensity = 1e-300\n",
        "sources[0].density = 1e-300 is not allowed: must lie in [1.17549e-38, 1e+06]",
    ),
    (
        MINIMAL + "[[fluid]]\nshape = 'circle'\nposition = [4, 4]\nradius = 2\ndensity = 1e-40\n",
        "fluid[0].density = 1e-40 is not allowed: must lie in [1.17549e-38",
    ),
    ("[grid]\nwidth = 32\nwidth = 33\n", "not valid TOML"),
    (
        MINIMAL + "[force]\nkind = 'none'\nstrength = 0.1\n",
        'force.strength = 0.1 is not allowed: only kind = "stir" uses it',
    ),
]


@pytest.mark.parametrize("text,message", BAD_SCENES, ids=[m for _, m in BAD_SCENES])
def test_scene_errors_name_the_file_and_the_key(text, message, tmp_path):
    with pytest.raises(SceneError) as error:
        parse_scene(text, "my.toml", tmp_path)
    assert str(error.value).startswith("my.toml: ")
    assert message in str(error.value)


def test_unknown_scene_name():
    with pytest.raises(SceneError, match="neither a scene file nor a built-in scene"):
        resolve("no-such-scene")


def test_build_errors_name_the_emitter(tmp_path):
    text = MINIMAL + "[[sinks]]\nposition = [500, 500]\nradius = 2\n"
    with pytest.raises(SceneError, match=r"my.toml: sinks\[0\]\.position .*covers no fluid cell"):
        build(parse_scene(text, "my.toml", tmp_path))


def test_a_picture_that_gives_no_fluid_is_refused(tmp_path):
    Image.fromarray(np.zeros((6, 8, 4), np.uint8)).save(tmp_path / "clear.png")
    text = MINIMAL + "[[fluid]]\nshape = 'image'\nfile = 'clear.png'\nmass = 'uniform'\n"
    with pytest.raises(SceneError, match=r"fluid\[0\]\.file = .*clear.png.* transparent everywhere"):
        build(parse_scene(text, "my.toml", tmp_path))


def test_a_picture_s_fluid_takes_no_colour(tmp_path):
    Image.fromarray(np.full((6, 8, 4), 255, np.uint8)).save(tmp_path / "white.png")
    text = MINIMAL + "[[fluid]]\nshape = 'image'\nfile = 'white.png'\ncolour = [1, 0, 0]\n"
    with pytest.raises(SceneError, match=r"fluid\[0\]\.colour = \[1, 0, 0\] is not allowed: an image's fluid takes"):
        parse_scene(text, "my.toml", tmp_path)


def test_fluid_outside_the_grid_is_refused(tmp_path):
    text = MINIMAL + "[[fluid]]\nshape = 'circle'\nposition = [500, 500]\nradius = 3\n"
    with pytest.raises(SceneError, match=r"my.toml: fluid\[0\]\.shape = 'circle' .*covers no cell of the 32 x 24 grid"):
        build(parse_scene(text, "my.toml", tmp_path))


def test_fluid_wholly_under_obstacles_is_refused(tmp_path):
    text = MINIMAL + "[[fluid]]\nshape = 'all'\n[[obstacles]]\nposition = [16, 12]\nsize = [32, 24]\n"
    with pytest.raises(
        SceneError, match=r"my.toml: fluid\[0\]\.shape = 'all' .*obstacles fill all the cells it covers"
    ):
        build(parse_scene(text, "my.toml", tmp_path))
    partly = text.replace("size = [32, 24]", "size = [30, 24]")
    assert build(parse_scene(partly, "my.toml", tmp_path)).total_mass() > 0


@pytest.mark.parametrize(
    "table,misspelt",
    [
        ("[[sources]]\nposition = [4, 4]\nraduis = 2\n", r"sources\[0\]\.raduis = 2 .* did you mean 'radius'"),
        (
            "[[obstacles]]\nshap = 'circle'\nposition = [5, 5]\nradius = 3\n",
            r"obstacles\[0\]\.shap = 'circle' .*'shape'",
        ),
        ("[[fluid]]\nshpe = 'circle'\nposition = [5, 5]\nradius = 3\n", r"fluid\[0\]\.shpe = 'circle' .*'shape'"),
    ],
)
def test_a_misspelt_optional_key_is_named_before_what_its_absence_led_to(table, misspelt):
    """An optional key misspelt is absent: the error it leads to (a shape that takes other keys,
    no radius nor size) would name what the user did not write."""
    with pytest.raises(SceneError, match=f"my.toml: {misspelt}"):
        parse_scene(MINIMAL + table, "my.toml")
    with pytest.raises(SceneError, match="my.toml: gird = .* unknown key; did you mean 'grid'"):
        parse_scene(MINIMAL.replace("grid", "gird"), "my.toml")
    with pytest.raises(SceneError, match="my.toml: .*digits"):  # tomllib's own ValueError, before any table
        parse_scene("[grid]\nwidth = " + "1" * 5000 + "\nheight = 4\n", "my.toml")


def test_scene_files_with_a_byte_order_mark_or_through_a_pipe_load_and_endless_files_are_refused(tmp_path, monkeypatch):
    import os
    import threading

    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + MINIMAL.encode())
    assert load_scene(tmp_path / "bom.toml").width == 32
    assert parse_scene((tmp_path / "bom.toml").read_text(encoding="utf-8")).width == 32  # read by hand
    os.mkfifo(tmp_path / "pipe")  # as `reflow run <(cat s.toml)` gives it
    writer = threading.Thread(target=(tmp_path / "pipe").write_text, args=(MINIMAL,))
    writer.start()
    assert load_scene(tmp_path / "pipe").height == 24
    writer.join()
    picture, pipes = tmp_path / "caller", tmp_path / "pipes"  # a pipe's pictures are its caller's
    picture.mkdir()
    pipes.mkdir()
    Image.new("RGB", (4, 4)).save(picture / "walls.png")
    os.mkfifo(pipes / "scene")
    obstacle = MINIMAL + '[[obstacles]]\nshape = "image"\nfile = "walls.png"\n'
    writer = threading.Thread(target=(pipes / "scene").write_text, args=(obstacle,))
    writer.start()
    monkeypatch.chdir(picture)
    (read,) = load_scene(pipes / "scene").obstacles
    writer.join()
    assert read.picture.file.resolve() == picture / "walls.png"
    for endless in ("/dev/zero", tmp_path / "huge.toml"):
        (tmp_path / "huge.toml").write_text(MINIMAL + "#" * MAX_SCENE_BYTES)
        with pytest.raises(SceneError, match=f"{endless}: more than a scene file's {MAX_SCENE_BYTES} bytes"):
            load_scene(endless)


def _mutate(text: str, rng: random.Random) -> str:
    chars = list(text)
    for _ in range(rng.randint(1, 6)):
        op = rng.random()
        i = rng.randrange(len(chars) + 1)
        if op < 0.3 and chars:
            del chars[min(i, len(chars) - 1)]
        elif op < 0.6:
            chars.insert(i, rng.choice("[]{}=\",.#\n -0123456789e_abcxyz'\\\x00é"))
        elif op < 0.8 and chars:
            j = min(i, len(chars) - 1)
            chars[j] = rng.choice("0123456789-.e[]")
        else:
            chars[i:i] = list(
                rng.choice(
                    [
                        "\n[[sources]]\n",
                        "\nradius = 1e400\n",
                        "\nwidth = -1\n",
                        " = [[]]",
                        "\n[params]\ndt = nan\n",
                        "\nsize = [0, 0]\n",
                    ]
                )
            )
    return "".join(chars)


def test_fuzzed_scene_files_never_crash(tmp_path):
    rng = random.Random(7)
    texts = [resolve(name).text for name in builtin_scenes()]
    outcomes = {"ok": 0, "error": 0}
    for case in range(400):
        text = _mutate(rng.choice(texts), rng)
        try:
            scene = parse_scene(text, "fuzz.toml", tmp_path)
        except SceneError as error:
            assert str(error).startswith("fuzz.toml: ")
            outcomes["error"] += 1
        else:
            assert scene.width >= 1 and scene.height >= 1
            outcomes["ok"] += 1
    assert outcomes["error"] > 100  # the mutations do break files


def test_fraction_units_scale_with_the_grid(tmp_path):
    text = textwrap.dedent("""
        [grid]
        width = 40
        height = 20
        units = "fraction"
        [[fluid]]
        position = [0.25, 0.5]
        size = [0.5, 1.0]
    """)
    scene = parse_scene(text, "f.toml", tmp_path)
    for size in ((40, 20), (80, 40)):
        sim = build(scene, size=size)
        mass = sim.read()["mass"]
        rest = np.float32(sim.params.rest_mass)
        assert (mass[:, : size[0] // 2] == rest).all() and mass[:, size[0] // 2 :].max() == 0.0
    # a plane's normal is a direction: one too small to divide by the grid's sides is still one
    tiny = text.replace("size = [0.5, 1.0]", 'shape = "plane"\nnormal = [5e-324, 0.0]').replace("0.25", "0.5")
    assert "normal" in tiny
    mass = build(parse_scene(tiny, "f.toml", tmp_path)).read()["mass"]
    assert (mass[:, :20] > 0).all() and mass[:, 20:].max() == 0.0


def test_a_whole_grid_mask_scales_with_size_in_fraction_units(tmp_path):
    mask = np.zeros((12, 16), bool)
    mask[2:4, 4:12] = True  # a wall: rows 2-3, columns 4-11
    mask[5:11, 9] = True  # a wall one cell thick: column 9
    np.save(tmp_path / "walls.npy", mask)
    np.save(tmp_path / "small.npy", np.ones((10, 10), bool))
    text = """
        [grid]
        width = 16
        height = 12
        units = "{units}"
        [[obstacles]]
        shape = "mask"
        file = "walls.npy"
    """
    text = textwrap.dedent(text)
    fraction = parse_scene(text.format(units="fraction"), "s", tmp_path)
    np.testing.assert_array_equal(build(fraction).obstacles, mask)
    np.testing.assert_array_equal(build(fraction, size=(32, 24)).obstacles, np.repeat(np.repeat(mask, 2, 0), 2, 1))
    halved = build(fraction, size=(8, 6)).obstacles  # a cell is solid where any of the four it covers was
    np.testing.assert_array_equal(halved, mask.reshape(6, 2, 8, 2).any(axis=(1, 3)))
    assert halved[3:5, 4].all()  # the thin wall stays whole
    other = parse_scene(text.format(units="fraction").replace("walls.npy", "small.npy"), "s", tmp_path)
    with pytest.raises(SceneError, match=r"resized from the scene's \(12, 16\), a mask of that shape is resampled"):
        build(other, size=(32, 24))
    with pytest.raises(
        SceneError, match=r"the scene's grid \(12, 16\) is resized to it, and a mask scales with the grid only"
    ):
        build(parse_scene(text.format(units="cells"), "s", tmp_path), size=(32, 24))


def test_velocities_beyond_max_speed_are_warned_of_by_their_keys():
    """The step clamps each velocity component to max_speed: a faster fluid or source is said, not silently slowed."""
    text = MINIMAL + (
        "[[fluid]]\nshape = 'rectangle'\nposition = [8, 12]\nsize = [8, 8]\nvelocity = [5.0, 0.0]\n"
        "[[sources]]\nposition = [24, 12]\nradius = 2\nvelocity = [0.0, -3.0]\nrate = 1.0\n"
    )
    with pytest.warns(UserWarning) as said:
        build(parse_scene(text, "s"))
    assert [str(w.message) for w in said] == [
        "s: fluid[0].velocity = [5.0, 0.0] is beyond max_speed = 0.51: the first step clamps each component to it",
        (
            "s: sources[0].velocity = [0.0, -3.0] is beyond max_speed = 0.51: the step clamps each component of "
            "the source's fluid to it"
        ),
    ]


def test_a_scene_s_fluid_and_sources_fill_to_the_mass_at_rest():
    """By default a region holds Params.rest_mass a cell, at zero pressure: a block of it without gravity
    stays where it is (filled to rest_density, 17 % above it on the 3x3 stencil, it spread by 10 cells)."""
    text = MINIMAL + (
        "[params]\ngravity = [0.0, 0.0]\n"
        "[[fluid]]\nshape = 'rectangle'\nposition = [8, 12]\nsize = [16, 24]\n"
        "[[sources]]\nposition = [28, 12]\nradius = 2\n"
    )
    sim = build(parse_scene(text, "s"))
    rest = np.float32(sim.params.rest_mass)
    assert (sim.read()["mass"][:, :16] == rest).all()
    sim.step(300)
    state = sim.read()
    assert np.abs(state["velocity"][:, :16]).max() == 0.0 and (state["mass"][:, :16] == rest).all()
    assert state["mass"][12, 28] == rest  # the source's cells are filled to it too


def test_a_stiffness_beyond_the_step_s_reach_is_warned_of_by_the_scene():
    with pytest.warns(UserWarning, match=r"^s: params: the speed of sound c = 1 cells per unit time \(stiffness = 1\)"):
        build(parse_scene(MINIMAL + "[params]\nstiffness = 1.0\n", "s"))


@pytest.mark.parametrize("obstacles", [False, True])
def test_a_picture_scene_is_kept_in_its_checkpoints(tmp_path, monkeypatch, obstacles):
    """``reflow view photo.png`` builds its scene in code: its checkpoints had held no scene, and
    ``reflow run --resume`` refused them. They hold its TOML, with the picture's absolute path."""
    from reflow.io import checkpoint
    from reflow.scene.pictures import fluid_picture_scene, obstacle_picture_scene

    pixels = np.full((12, 16, 3), 255, np.uint8)
    pixels[4:8, 6:10] = 0  # a dark block in the middle: an obstacle, or black fluid
    Image.fromarray(pixels).save(tmp_path / "photo.png")
    monkeypatch.chdir(tmp_path)
    scene = (obstacle_picture_scene if obstacles else fluid_picture_scene)("photo.png", 32, 24, steps=10)
    sim = build(scene)
    sim.step(4)
    checkpoint.save(sim, tmp_path / "c.npz")
    monkeypatch.chdir(tmp_path.parent)  # resumed from elsewhere
    resumed = checkpoint.load(tmp_path / "c.npz")
    assert resumed.scene is not None and resumed.scene.grid_size == (32, 24)
    assert resumed.scene.text == scene.text and str(tmp_path / "photo.png") in scene.text


def test_what_is_no_scene_or_no_size_is_named():
    for refused, error, message in (
        (lambda: parse_scene(None), SceneError, "scene: text = NoneType is not allowed: expected the scene's TOML"),
        (lambda: build("dam-break"), TypeError, "scene = 'dam-break' is not allowed: expected a Scene"),
        (
            lambda: build(resolve("dam-break"), size=3),
            SceneError,
            r"dam-break: size = 3 is not allowed: expected \(w, h\)",
        ),
        (lambda: build(resolve("dam-break"), size="8x8"), SceneError, "dam-break: size = '8x8' is not allowed"),
        (
            lambda: parse_scene("[grid]\nwidth = 8\nheight = 8\n[params]\na = " + "[" * 600 + "]" * 600),
            SceneError,
            "scene: not a scene: its arrays or tables are nested too deeply to read",
        ),
    ):
        with pytest.raises(error, match=message):
            refused()


def test_a_picture_that_is_no_file_or_has_too_long_a_name_is_named(tmp_path):
    import os

    os.mkfifo(tmp_path / "pipe.png")
    long = "a" * 300 + ".png"
    for file, message in (("pipe.png", "it is not a regular file"), (long, "a name in it is longer than 255 bytes")):
        text = MINIMAL + f"[[fluid]]\nshape = 'image'\nfile = '{file}'\n"
        with pytest.raises(SceneError, match=f"fluid\\[0\\].file = .* is not allowed: {message}"):
            parse_scene(text, "s.toml", tmp_path)
    with pytest.raises(SceneError, match="scene = 'bbbb.*is not allowed: a name in it is longer than 255 bytes"):
        resolve("b" * 300 + ".toml")


def test_an_obstacle_that_covers_no_cell_is_said():
    scene = parse_scene(MINIMAL + "[[obstacles]]\nposition = [500, 500]\nsize = [4, 4]\n", "s.toml")
    with pytest.warns(UserWarning, match=r"s.toml: obstacles\[0\] covers no cell of the grid"):
        build(scene)
