"""Images as obstacles and as fluid, and images that cannot be used."""

import numpy as np
import pytest
from PIL import Image

import reflow
from reflow.io.images import load_fluid, load_image, obstacle_mask
from reflow.scene import build, parse_scene


def save(tmp_path, name, pixels, mode=None):
    path = tmp_path / name
    Image.fromarray(pixels, mode).save(path)
    return path


def test_image_is_resampled_with_row_zero_at_the_bottom(tmp_path):
    pixels = np.zeros((20, 10, 3), np.uint8)
    pixels[:10] = 255  # white top half, in image order
    rgba = load_image(save(tmp_path, "half.png", pixels), (5, 8))
    assert rgba.shape == (8, 5, 4)
    assert rgba[-1, :, 0].min() > 0.95 and rgba[0, :, 0].max() < 0.05  # the white half is up


def test_wide_greys_are_scaled_not_clipped(tmp_path):
    ramp = np.tile(np.linspace(0, 65535, 8).astype(np.uint16), (2, 1))
    path = tmp_path / "ramp16.png"
    Image.fromarray(ramp).save(path)  # a 16-bit grey PNG
    grey = load_image(path, (8, 2))[0, :, 0]
    np.testing.assert_allclose(grey, np.linspace(0, 1, 8), atol=1 / 255)
    floats = tmp_path / "ramp.tiff"
    Image.fromarray(np.tile(np.linspace(0, 1, 8, dtype=np.float32), (2, 1))).save(floats)
    np.testing.assert_allclose(load_image(floats, (8, 2))[0, :, 0], np.linspace(0, 1, 8), atol=1 / 255)
    # as fluid by brightness, their own values, not their 8-bit rounding
    for picture, full in ((path, 65535.0), (floats, 1.0)):
        mass, _ = load_fluid(picture, (8, 2), mass="brightness")
        expected = np.asarray(Image.open(picture), np.float64)[0] / full
        np.testing.assert_allclose(mass[0], expected, rtol=1e-6, atol=1e-7)
    # its tRNS grey stays transparent
    see_through = tmp_path / "ramp16t.png"
    Image.fromarray(ramp).save(see_through, transparency=int(ramp[0, 3]))
    alpha = load_image(see_through, (8, 2))[0, :, 3]
    np.testing.assert_array_equal(alpha, np.where(np.arange(8) == 3, 0.0, 1.0))


def test_exif_orientation_is_applied(tmp_path):
    pixels = np.zeros((16, 32, 3), np.uint8)
    pixels[:, :16] = 255  # stored: white on the left
    exif = Image.Exif()
    exif[0x0112] = 6  # shown rotated 90 degrees clockwise: white on top, and portrait
    path = tmp_path / "rotated.jpg"
    Image.fromarray(pixels).save(path, exif=exif, quality=95)
    rgba = load_image(path, (16, 32))
    assert rgba[-1, :, 0].min() > 0.9 and rgba[0, :, 0].max() < 0.1  # row 0 at the bottom: white is up


def test_resampled_alpha_does_not_ring_beside_an_edge(tmp_path):
    pixels = np.zeros((48, 64, 4), np.uint8)
    pixels[:, 16:48] = (200, 50, 50, 128)  # a half-transparent band between two clear ones
    path = save(tmp_path, "band.png", pixels)
    rgba = load_image(path, (32, 24))
    mass, _ = load_fluid(path, (32, 24), "uniform")
    assert mass.sum() == 16 * 24  # its 16 columns, not a column of ringing either side
    np.testing.assert_allclose(rgba[..., 3][:, 8:24], 128 / 255)


@pytest.mark.parametrize("mass_source", ["uniform", "alpha", "brightness"])
def test_an_enlarged_picture_puts_no_mass_beyond_its_edge(tmp_path, mass_source):
    """A white square, transparent around it or on opaque black, enlarged 8 times: mass only within
    half a pixel (4 cells) of the square's edge, and exactly in it with "uniform" (Lanczos' ringing,
    or any alpha above 0, had put mass all around)."""
    pixels = np.zeros((16, 16, 4), np.uint8)
    pixels[..., 3] = 255 if mass_source == "brightness" else 0
    pixels[4:12, 4:12] = 255
    mass, colour = load_fluid(save(tmp_path, "square.png", pixels), (128, 128), mass_source, 2.0)
    square = np.zeros((128, 128), bool)
    square[32:96, 32:96] = True
    if mass_source == "uniform":
        np.testing.assert_array_equal(mass, 2.0 * square)
    else:
        near = np.zeros((128, 128), bool)
        near[28:100, 28:100] = True
        assert not mass[~near].any() and mass.max() <= 2.0 and (mass[36:92, 36:92] == 2.0).all()
        assert mass.sum() == pytest.approx(2.0 * square.sum(), rel=1e-3)  # the ramp moves mass, keeps its total
    np.testing.assert_allclose(colour[56:72, 56:72], 1.0, atol=1 / 255)


def test_obstacle_selections(tmp_path):
    rgba = np.zeros((4, 4, 4))
    rgba[..., 3] = 1.0
    rgba[0, 0, :3] = 1.0  # one white pixel
    rgba[1, 1] = (1.0, 0.0, 0.0, 1.0)
    rgba[2, 2, 3] = 0.0  # one transparent pixel
    dark = obstacle_mask(rgba, "dark")
    assert not dark[0, 0] and not dark[2, 2] and dark[3, 3]
    assert obstacle_mask(rgba, "colour", 0.2, colour=(1, 0, 0)).sum() == 1
    assert obstacle_mask(rgba, "alpha").sum() == 15
    # a transparent pixel is not seen, whatever colour it stores (black, here)
    assert not obstacle_mask(rgba, "colour", 0.2, colour=(0, 0, 0))[2, 2]
    with pytest.raises(ValueError, match="select = 'bright'"):
        obstacle_mask(rgba, "bright")


def test_image_obstacles_hold_fluid(tmp_path):
    # a cup: dark walls and floor in an image; fluid poured in stays inside and off the walls
    pixels = np.full((40, 40), 255, np.uint8)
    pixels[10:36, 8:11] = 0
    pixels[10:36, 29:32] = 0
    pixels[33:36, 8:32] = 0
    cup = save(tmp_path, "cup.png", pixels)
    text = f"""
        [grid]
        width = 40
        height = 40
        [params]
        gravity = [0.0, -0.02]
        [[obstacles]]
        shape = "image"
        file = "{cup.name}"
        [[fluid]]
        position = [20, 20]
        size = [16, 10]
    """
    sim = build(parse_scene(text, "cup.toml", tmp_path))
    solid = sim.obstacles
    inside = np.zeros((40, 40), bool)
    inside[4:30, 11:29] = True  # rows are y up: the cup's inside above its floor
    mass0 = sim.total_mass()
    sim.step(600)
    mass = sim.read()["mass"]
    assert mass[solid].max() == 0.0
    assert mass[inside].sum() > 0.99 * mass0
    assert sim.total_mass() == pytest.approx(mass0, rel=1e-5)


def test_animated_image_conserves_mass_and_dye(tmp_path):
    rng = np.random.default_rng(3)
    picture = save(tmp_path, "p.png", rng.integers(0, 256, (24, 32, 3), dtype=np.uint8))
    text = f"""
        [grid]
        width = 32
        height = 24
        units = "fraction"
        [params]
        gravity = [0.0, 0.0]
        [[fluid]]
        shape = "image"
        file = "{picture.name}"
        mass = "brightness"
        [force]
        strength = 0.01
        wavelength = 0.5
    """
    sim = build(parse_scene(text, "p.toml", tmp_path))
    s = sim.read()
    mass0 = s["mass"].astype(float).sum()
    dye0 = (s["mass"][..., None] * s["colour"]).astype(float).sum((0, 1))
    sim.step(300)
    s = sim.read()
    assert s["mass"].astype(float).sum() == pytest.approx(mass0, rel=1e-5)
    # colour is carried mass-weighted, so the total of mass x colour is conserved too
    np.testing.assert_allclose((s["mass"][..., None] * s["colour"]).astype(float).sum((0, 1)), dye0, rtol=1e-5)
    assert s["colour"].min() >= 0.0 and s["colour"].max() <= 1.0


def test_fluid_mass_sources(tmp_path):
    pixels = np.zeros((2, 2, 4), np.uint8)
    pixels[1, 0] = (255, 255, 255, 255)  # row 0 at the bottom: the image's second row
    pixels[1, 1] = (255, 255, 255, 128)
    pixels[0, 0] = (0, 0, 0, 255)
    pixels[0, 1] = (255, 255, 255, 0)
    path = save(tmp_path, "four.png", pixels)
    mass, colour = load_fluid(path, (2, 2), "alpha", 2.0)
    np.testing.assert_allclose(mass, [[2.0, 2 * 128 / 255], [2.0, 0.0]])
    mass, _ = load_fluid(path, (2, 2), "brightness")
    np.testing.assert_allclose(mass, [[1.0, 128 / 255], [0.0, 0.0]], atol=1 / 255)
    mass, _ = load_fluid(path, (2, 2), "uniform")
    np.testing.assert_allclose(mass, [[1.0, 1.0], [1.0, 0.0]])
    np.testing.assert_allclose(colour[0, 0], 1.0, atol=1 / 255)
    faint = save(tmp_path, "faint.png", np.full((2, 2, 4), 12, np.uint8))  # grey 12 at alpha 12
    mass, _ = load_fluid(faint, (2, 2), "brightness")
    np.testing.assert_allclose(mass, (12 / 255) ** 2, rtol=1e-5)  # rounded to 8 bits, it had been 0


def test_load_fluid_refuses_a_bad_mass_source_and_density(tmp_path):
    path = save(tmp_path, "white.png", np.full((4, 4, 4), 255, np.uint8))
    with pytest.raises(ValueError, match=r"mass = 'bright'"):
        load_fluid(path, (4, 4), "bright")
    with pytest.raises(ValueError, match=r"density = 0"):
        load_fluid(path, (4, 4), "alpha", 0.0)


def test_unusable_images_give_clear_errors(tmp_path, monkeypatch):
    garbage = tmp_path / "garbage.png"
    garbage.write_bytes(b"\x89PNG not really")
    with pytest.raises(ValueError, match="image = .*garbage.png.* not an image Pillow can read"):
        load_image(garbage, (4, 4))
    truncated = tmp_path / "truncated.png"
    good = save(tmp_path, "good.png", np.zeros((64, 64, 3), np.uint8) + 100)
    truncated.write_bytes(good.read_bytes()[:60])
    with pytest.raises(ValueError, match="truncated.png"):
        load_image(truncated, (4, 4))
    with pytest.raises(ValueError, match="no such file"):
        load_image(tmp_path / "missing.png", (4, 4))
    with pytest.raises(ValueError, match="is a folder"):
        load_image(tmp_path, (4, 4))
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 2048)  # 4096 pixels: past the warning, which a big photo passes
    assert load_image(good, (4, 4)).shape == (4, 4, 4)
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 2047)  # a 64x64 image is now a decompression bomb
    with pytest.raises(ValueError, match="too large to load safely"):
        load_image(good, (4, 4))


def test_image_errors_in_a_scene_name_the_key(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"nope")
    text = '[grid]\nwidth = 8\nheight = 8\n[[obstacles]]\nshape = "image"\nfile = "bad.png"\n'
    with pytest.raises(ValueError, match=r"s.toml: obstacles\[0\]\.file = .*bad.png"):
        build(parse_scene(text, "s.toml", tmp_path))
    good = save(tmp_path, "good.png", np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(
        ValueError, match=r'obstacles\[0\]\.colour = \[1, 0, 0\] is not allowed: only select = "colour"'
    ):
        parse_scene(text.replace("bad.png", good.name) + "colour = [1, 0, 0]\n", "s.toml", tmp_path)
    with pytest.raises(ValueError, match=r"obstacles\[0\]\.threshold = 1.5 is not allowed: must lie in \[0, 1\]"):
        parse_scene(text.replace("bad.png", good.name) + "threshold = 1.5\n", "s.toml", tmp_path)
    assert reflow.Simulation(4, 4).total_mass() == 0.0  # the GPU context is fine


def test_a_faint_picture_keeps_its_mass_when_shrunk(tmp_path):
    """The alpha is averaged in float32: in 8 bits one opaque pixel of seven rounded to 36/255."""
    pixels = np.zeros((1, 7, 4), np.uint8)
    pixels[..., :3] = 255
    pixels[0, 0, 3] = 255
    Image.fromarray(pixels).save(tmp_path / "seven.png")
    for mass in ("alpha", "brightness"):
        np.testing.assert_allclose(load_fluid(tmp_path / "seven.png", (1, 1), mass)[0], [[1 / 7]], rtol=1e-6)
