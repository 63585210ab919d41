"""The public API: reading and writing the state, rendering, diagnostics, bad input."""

import warnings

import numpy as np
import pytest

import reflow
from reflow.gpu import shaders
from reflow.sim.params import MAX_MASS
from tests.conftest import random_state, sim_centres


def test_read_write_round_trip(rng):
    sim = reflow.Simulation(12, 9)
    state = random_state(sim, rng)
    s = sim.read()
    assert s["position"].shape == (9, 12, 2) and s["velocity"].shape == (9, 12, 2)
    assert s["mass"].shape == (9, 12) and s["colour"].shape == (9, 12, 3)
    np.testing.assert_allclose(s["mass"], state.mass, rtol=1e-7)
    np.testing.assert_allclose(s["position"], sim_centres(sim) + state.offset, atol=1e-6)
    sim.write(mass=np.zeros((9, 12)))
    after = sim.read()
    assert after["mass"].sum() == 0
    np.testing.assert_array_equal(after["velocity"], s["velocity"])  # the other fields are kept


def test_row_zero_is_the_bottom():
    sim = reflow.Simulation(8, 6, gravity=(0.0, -0.1))
    mass = np.zeros((6, 8))
    mass[4, 3] = 1.0  # y = 4, x = 3
    sim.write(mass=mass)
    sim.step(20)
    s = sim.read()
    y, x = np.unravel_index(np.argmax(s["mass"]), s["mass"].shape)
    assert y == 0  # it fell to row 0
    assert s["position"][y, x, 1] < 1.0


BAD_WRITES = [
    ({"mass": np.zeros((5, 4))}, "mass", "shape"),
    ({"mass": -np.ones((4, 5))}, "mass", "[0,"),
    ({"mass": np.full((4, 5), np.nan)}, "mass", "finite"),
    ({"mass": np.zeros((4, 5), complex)}, "mass", "real-valued"),
    ({"mass": np.array([["a"] * 5] * 4)}, "mass", "real-valued"),
    ({"velocity": np.zeros((4, 5))}, "velocity", "shape"),
    ({"velocity": np.full((4, 5, 2), np.inf)}, "velocity", "finite"),
    ({"colour": np.full((4, 5, 3), 2.0)}, "colour", "[0, 1]"),
    ({"position": np.zeros((4, 5, 2))}, "position", "own cell"),
]


@pytest.mark.parametrize("fields,name,allowed", BAD_WRITES, ids=[b[1] + ":" + b[2] for b in BAD_WRITES])
def test_bad_write_is_refused_and_loses_nothing(fields, name, allowed):
    sim = reflow.Simulation(5, 4)
    sim.write(mass=np.ones((4, 5)))
    with pytest.raises(ValueError) as error:
        sim.write(**fields)
    assert str(error.value).startswith(name) and allowed in str(error.value)
    assert sim.total_mass() == pytest.approx(20.0)


def test_velocities_are_bounded_by_what_the_storage_and_the_step_reach():
    """fp32 takes up to 1e6, or at a small dt the step's own reach R / dt; the packed storage
    holds R / dt at most, and says so rather than clip what it cannot store."""
    fast = reflow.Simulation(4, 3, dt=1e-6, stencil_radius=2, viscosity=0.0)
    fast.write(velocity=np.full((3, 4, 2), 1.5e6))
    assert fast.read()["velocity"].max() == np.float32(1.5e6)
    packed = reflow.Simulation(4, 3, storage="packed")
    packed.write(velocity=np.full((3, 4, 2), -1.0))
    with pytest.raises(ValueError, match=r"velocity = .* must lie in \[-1, 1\]"):
        packed.write(velocity=np.full((3, 4, 2), 3.0))
    assert packed.read()["velocity"].min() == -1.0
    # a longer step clips the stored velocities to its R / dt, as float32 holds it: they write back
    with pytest.warns(UserWarning, match="speed of sound"):
        packed.set_params(dt=1.3)
    packed.write(**packed.read())


def test_a_cell_may_gather_more_than_is_written_and_still_restart():
    """MAX_MASS bounds what write() puts in a cell; cells that gather several such masses make a
    state that a checkpoint keeps and restores."""
    sim = reflow.Simulation(8, 6, gravity=(0.0, 0.0))
    mass = np.zeros(sim.shape)
    mass[2:4, 2:6] = MAX_MASS
    velocity = np.zeros(sim.shape + (2,))
    velocity[2:4, 2:4, 0], velocity[2:4, 4:6, 0] = 0.3, -0.3
    sim.write(mass=mass, velocity=velocity)
    sim.step(20)
    assert sim.read()["mass"].max() > MAX_MASS
    again = reflow.Simulation.from_snapshot(sim.snapshot())
    np.testing.assert_array_equal(again.read()["mass"], sim.read()["mass"])
    # a grid full of it, whose total the gather's rounding lifts a little
    full = reflow.Simulation(16, 16, gravity=(0.0, 0.0))
    full.write(mass=np.full(full.shape, MAX_MASS), velocity=np.random.default_rng(1).uniform(-0.3, 0.3, (16, 16, 2)))
    full.step(50)
    reflow.Simulation.from_snapshot(full.snapshot())


def test_mass_cannot_be_written_into_obstacles():
    sim = reflow.Simulation(5, 4)
    mask = np.zeros((4, 5), bool)
    mask[1, 2] = True
    sim.set_obstacles(mask)
    with pytest.raises(ValueError, match=r"mass .*obstacle cells hold no mass.*\(1, 2\)"):
        sim.write(mass=np.ones((4, 5)))
    with pytest.raises(ValueError, match="mask"):
        sim.set_obstacles(np.zeros((5, 4), bool))
    with pytest.raises(ValueError, match="mask"):
        sim.set_obstacles(np.full((4, 5), 0.5))


@pytest.mark.parametrize(
    "call,field",
    [
        (lambda s: s.add_source((2, 2), 1.0, rate=1.0, density=1.0), "rate"),
        (lambda s: s.add_source((2, 2), rate=1.0), "radius"),
        (lambda s: s.add_source((2, 2), -1.0, rate=1.0), "radius"),
        (lambda s: s.add_source((2, 2), 1.0, rate=1.0, colour=(2, 0, 0)), "colour[0]"),
        (lambda s: s.add_source((2, 2), 1.0, rate=1.0, velocity=(np.nan, 0)), "velocity[0]"),
        (lambda s: s.add_source((500, 500), 1.0, rate=1.0), "position"),
        (lambda s: s.add_sink((2, 2), size=(0, 3)), "size"),
        (lambda s: s.add_sink((2, 2), 1.0, rate=-2.0), "rate"),
        (lambda s: s.step(-1), "n"),
        (lambda s: s.step(2.5), "n"),
        (lambda s: s.write(mass=[[1.0, 2.0], [3.0]]), "mass"),
        (lambda s: s.set_obstacles([[True, False], [True]]), "mask = '[[True, False], [True]]' is not allowed"),
        (lambda s: s.set_force_field(np.zeros((10, 10, 3))), "force_field"),
        (lambda s: s.render("curl"), "mode"),
        (lambda s: s.render("density", colormap="jet"), "colormap"),
        (lambda s: s.render("colour", colormap="inferno"), "colormap"),
        (lambda s: s.render("colour", scale=1.0), "scale"),
        (lambda s: s.render("speed", scale=0.0), "scale"),
        (lambda s: s.render("pressure", scale=float("nan")), "scale"),
        (lambda s: s.render("vorticity", scale="big"), "scale"),
        (lambda s: s.default_render_scale("colour"), "mode"),
        (lambda s: s.paint((500, 500), 2.0), "position = (500.0, 500.0) is not allowed: the painted disc"),
    ],
)
def test_bad_calls_name_the_field(call, field):
    sim = reflow.Simulation(10, 10)
    with pytest.raises(ValueError) as error:
        call(sim)
    assert str(error.value).startswith(field)


def test_a_refused_force_field_keeps_the_one_in_use():
    field = np.zeros((10, 12, 2))
    field[..., 0] = 0.01
    sim = reflow.Simulation(12, 10, gravity=(0.0, 0.0))
    sim.write(mass=np.ones((10, 12)))
    sim.set_force_field(field)
    with pytest.raises(ValueError, match="force_field"):
        sim.set_force_field(np.zeros((10, 12, 3)))
    other = reflow.Simulation(12, 10, gravity=(0.0, 0.0))  # binds a field of its own, pushing the other way
    other.set_force_field(-field)
    other.step(1)
    sim.step(20)
    assert np.array_equal(sim.force_field, field.astype(np.float32))
    assert sim.momentum()[0] > 0  # still pushed along +x by its own field


def test_obstacles_that_cover_a_source_say_so():
    sim = reflow.Simulation(16, 12)
    sim.add_source((8.0, 6.0), 2.0, rate=1.0)
    solid = np.zeros((12, 16), bool)
    solid[3:10, 5:12] = True
    with pytest.warns(UserWarning, match=r"the source at \(8.0, 6.0\) now covers no fluid cell"):
        sim.set_obstacles(solid)


def test_numpy_step_counts_are_stored_as_int(tmp_path):
    sim = reflow.Simulation(8, 8)
    sim.step(np.int64(3))
    assert type(sim.step_count) is int and sim.step_count == 3
    sim.save(tmp_path / "c.npz")
    assert reflow.Simulation.load(tmp_path / "c.npz").step_count == 3


def test_diagnostics_match_the_state(rng):
    sim = reflow.Simulation(20, 16)
    random_state(sim, rng)
    s = sim.read()
    m = s["mass"].astype(np.float64)
    v = s["velocity"].astype(np.float64)
    d = sim.diagnostics()
    assert d["mass"] == pytest.approx(m.sum(), rel=1e-12)
    assert d["kinetic_energy"] == pytest.approx((0.5 * m * (v**2).sum(-1)).sum(), rel=1e-9)
    np.testing.assert_allclose(d["momentum"], (m[..., None] * v).sum((0, 1)), rtol=1e-9)
    assert d["max_speed"] == pytest.approx(np.linalg.norm(v, axis=-1)[m > 0].max(), rel=1e-6)
    assert d["filled_fraction"] == pytest.approx((m > 0).mean())
    assert sim.total_mass() == d["mass"] and sim.momentum() == d["momentum"]


def test_render_draws_the_state():
    sim = reflow.Simulation(16, 8)
    mass = np.zeros((8, 16))
    mass[1, 2] = 1.0
    colour = np.zeros((8, 16, 3))
    colour[1, 2] = (1.0, 0.0, 0.0)
    mask = np.zeros((8, 16), bool)
    mask[6, 12] = True
    sim.set_obstacles(mask)
    sim.write(mass=mass, colour=colour)
    image = sim.render()
    assert image.shape == (8, 16, 3) and image.dtype == np.uint8
    assert tuple(image[1, 2]) == (255, 0, 0)
    assert image[6, 12].min() > 50 and image[0, 0].max() == 0
    assert np.array_equal(sim.render(origin="upper"), image[::-1])
    for mode in ("density", "speed", "vorticity"):
        picture = sim.render(mode)
        assert picture[1, 2].max() > 0 and picture[0, 0].max() == 0
    assert sim.render("pressure")[0, 0].max() == 0  # empty cells are black in every mode but colour


def symmetric_set_up(rng, w, h):
    mass = np.zeros((h, w))
    mass[2:12, 4:16] = rng.uniform(0.5, 1.5, (10, 12))
    mass = mass + mass[:, ::-1]
    velocity = np.zeros((h, w, 2))
    velocity[..., 0] = np.where(mass > 0, 0.2, 0.0) * np.sign(np.arange(w) + 0.5 - w / 2)[None, :]
    return mass, velocity


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"stencil_radius": 2},
        {"pipeline": "fused"},
        {"pipeline": "blocked"},
        {"pipeline": "streamed"},
        {"storage": "packed"},
    ],
    ids=lambda p: ",".join(f"{k}={v}" for k, v in p.items()) or "default",
)
def test_mirror_symmetry_is_exact(rng, params):
    """A set-up symmetric under x -> W - x, walls, an obstacle and a brush on the axis included,
    stays symmetric bit for bit: every stencil sum adds a neighbour to its mirror image first
    (shaders/include/grid.glsl), a box's two pieces are split symmetrically (boxes.glsl), the brush
    measures from its centre before adding the offset, and packed words are signed. The flow is
    chaotic, so a rounding that differed on the two sides would grow to the flow's scale within a
    few hundred steps."""
    sim = reflow.Simulation(40, 30, **params)
    mass, velocity = symmetric_set_up(rng, 40, 30)
    solid = np.zeros((30, 40), bool)
    solid[14:18, 17:23] = True
    mass[solid], velocity[solid] = 0.0, 0.0
    sim.set_obstacles(solid)
    sim.write(mass=mass, velocity=velocity)
    sim.set_brush((20.0, 8.0), radius=6.0, velocity=(0.0, 0.25), strength=0.1)
    sim.step(300)
    s = sim.read()
    assert s["mass"].max() > 0 and np.abs(s["velocity"]).max() > 1e-3  # the flow did not just stop
    assert np.array_equal(s["mass"], s["mass"][:, ::-1])
    assert np.array_equal(s["velocity"][..., 0], -s["velocity"][:, ::-1, 0])
    assert np.array_equal(s["velocity"][..., 1], s["velocity"][:, ::-1, 1])


def test_mirror_symmetry_is_exact_in_3d(rng):
    """As in 2D, obstacles with edges and corners included: the walls judge every solid neighbour
    off the axes against the same displacement, so the order they are visited in does not matter."""
    sim = reflow.Simulation(24, 16, 6)
    mass = np.zeros((6, 16, 24))
    mass[:, 2:10, 3:12] = rng.uniform(0.5, 1.5, (6, 8, 9))
    mass = mass + mass[..., ::-1]
    solid = rng.random((6, 16, 24)) < 0.04
    solid = solid | solid[..., ::-1]
    mass[solid] = 0.0
    sim.set_obstacles(solid)
    sim.write(mass=mass)
    sim.set_brush((12.0, 6.0, 3.0), radius=5.0, velocity=(0.0, 0.25, 0.0), strength=0.1)
    sim.step(150)
    s = sim.read()
    assert np.array_equal(s["mass"], s["mass"][..., ::-1])
    assert np.array_equal(s["velocity"][..., 0], -s["velocity"][..., ::-1, 0])


@pytest.mark.parametrize("diffusion_radius", [0.01, 0.1, 0.49])
def test_a_diagonal_wall_one_cell_thick_holds_fluid_that_moves_two_cells_a_step(diffusion_radius):
    """On the 5x5 stencil a box may land two cells away, beyond a staircase of solid cells that
    touch only at their corners; the walls stop a box that would pass through one."""
    side = 48
    y, x = np.mgrid[0:side, 0:side]
    sim = reflow.Simulation(side, side, stencil_radius=2, diffusion_radius=diffusion_radius, gravity=(0.0, 0.0))
    sim.set_obstacles(x + y == 40)
    speed = 0.95 * sim.params.max_speed
    sim.add_source((12.0, 12.0), 3.0, velocity=(speed, speed), rate=1.0)
    sim.step(200)
    mass = sim.read()["mass"]
    assert mass[x + y < 40].sum() > 150 and mass[x + y > 40].sum() == 0.0


@pytest.mark.parametrize("stencil_radius, diffusion_radius", [(1, 0.01), (2, 0.1), (2, 0.49)])
def test_a_diagonal_plane_of_voxels_holds_fluid_in_3d(stencil_radius, diffusion_radius):
    """In 3D a box may pass through an edge voxel of a wall, such as (1, 1, 0), and leave it along
    z into (1, 1, 1) beyond the wall; the walls stop it there too. A jet along (1, 1, 1) at the
    plane x + y + z = 30 had carried up to a fifth of its mass through."""
    side = 20
    z, y, x = np.mgrid[0:side, 0:side, 0:side]
    sim = reflow.Simulation(
        side, side, side, stencil_radius=stencil_radius, diffusion_radius=diffusion_radius, gravity=(0.0, 0.0, 0.0)
    )
    sim.set_obstacles(x + y + z == 30)
    speed = 0.95 * sim.params.max_speed
    sim.add_source((6.0, 6.0, 6.0), 2.5, velocity=(speed, speed, speed), rate=2.0)
    sim.step(150)
    mass = sim.read()["mass"]
    assert mass[x + y + z < 30].sum() > 250 and mass[x + y + z > 30].sum() == 0.0


def test_no_cell_leaves_a_step_faster_than_the_speed_limit(rng):
    """A gathered velocity is a mean of clamped ones, but a sum of denormal masses rounds coarsely
    enough to make the mean far larger: the gather clamps it (and the colour) against that."""
    sim = reflow.Simulation(40, 30, gravity=(0.0, 0.0))
    limit = sim.params.max_speed
    mass = rng.choice([1e-45, 3e-45, 1e-44, 7e-44, 1.0], (30, 40))
    sim.write(mass=mass, velocity=rng.uniform(-limit, limit, (30, 40, 2)), colour=rng.random((30, 40, 3)))
    for _ in range(5):
        sim.step()
        s = sim.read()
        assert (
            np.abs(s["velocity"]).max() <= limit * (1 + 1e-6) and 0.0 <= s["colour"].min() <= s["colour"].max() <= 1.0
        )


def test_paint_and_removed_emitters_stay_counted():
    sim = reflow.Simulation(32, 32, gravity=(0.0, 0.0))
    added = sim.paint((16.0, 16.0), 4.0, colour=(1.0, 0.0, 0.0), density=2.0)
    assert added == pytest.approx(sim.total_mass(), rel=1e-7) and added > 0
    assert sim.injected_mass() == pytest.approx(added) and sim.emitters == ()
    sink = sim.add_sink((16.0, 16.0), 2.0)
    sim.step(3)
    removed = sim.removed_mass()
    sim.remove_emitter(sink)
    sim.step(3)
    assert sim.removed_mass() == pytest.approx(removed) and removed > 0
    assert sim.total_mass() == pytest.approx(added - removed, rel=1e-6)
    with pytest.raises(ValueError, match="emitter"):
        sim.remove_emitter(sink)


def test_brush_pushes_fluid_along_the_drag():
    sim = reflow.Simulation(48, 32, gravity=(0.0, 0.0))
    sim.write(mass=np.ones((32, 48)))
    sim.set_brush((24.0, 16.0), radius=8.0, velocity=(0.5, 0.0), strength=0.5)
    sim.step(10)
    px, py = sim.momentum()
    assert px > 10 * abs(py) and px > 0
    sim.set_brush(None)
    with pytest.raises(ValueError, match="strength"):
        sim.set_brush((1.0, 1.0), strength=-1.0)


def test_a_step_too_long_for_the_brush_is_refused():
    """The brush relaxes at ``strength`` per unit time: ``strength * dt`` beyond 1 overshoots, so a
    dt that would make it so is refused as set_brush refuses the strength, and nothing changes."""
    sim = reflow.Simulation(16, 12)
    sim.set_brush((8.0, 6.0), radius=4.0, velocity=(0.1, 0.0), strength=1.0)
    with pytest.raises(ValueError, match=r"dt = 4.0 is not allowed: the brush's strength 1 allows dt <= 1"):
        sim.set_params(dt=4.0, viscosity=0.05)
    assert sim.params.dt == 1.0 and sim.brush["strength"] == 1.0
    sim.set_brush(None)
    with pytest.warns(UserWarning, match="speed of sound"):
        sim.set_params(dt=4.0, viscosity=0.05)
    with pytest.warns(UserWarning, match="speed of sound"):
        reflow.Simulation.from_snapshot(sim.snapshot())
    # at a small dt the step's own speeds pass 1e6, and so may the brush's
    tiny = reflow.Simulation(16, 12, dt=1e-6, stencil_radius=2, viscosity=0.0)
    tiny.set_brush((8.0, 6.0), velocity=(0.9 * tiny.params.max_speed, 0.0), strength=1.0)
    assert tiny.brush["velocity"][0] > 1e6


def test_timed_step_names_every_pass():
    sim = reflow.Simulation(16, 16)
    sim.add_source((8.0, 8.0), 2.0)
    times = sim.timed_step()
    assert list(times) == ["emit", "density", "forces", "reintegrate"]
    assert all(t >= 0 for t in times.values()) and sim.step_count == 1


def test_simulations_that_share_programs_keep_their_own_parameters():
    """Simulations with the same shader defines share compiled programs: stepped in turn,
    each must run as it does alone, with its own grid size, gravity and brush."""

    def build(width, height, gravity):
        sim = reflow.Simulation(width, height, gravity=gravity)
        sim.write(mass=np.full((height, width), 0.5))
        sim.set_brush((width / 2, height / 2), radius=3.0, velocity=(0.2, 0.0))
        return sim

    alone = []
    for size, gravity in [((16, 12), (0.0, -0.004)), ((24, 20), (0.003, 0.002))]:
        sim = build(*size, gravity)
        sim.step(20)
        alone.append(sim.read())
        sim.release()
    first, second = build(16, 12, (0.0, -0.004)), build(24, 20, (0.003, 0.002))
    for _ in range(4):
        first.step(5)
        second.step(5)
    for sim, expected in zip((first, second), alone):
        for name, values in sim.read().items():
            np.testing.assert_array_equal(values, expected[name], err_msg=name)
    assert first.paint((8, 6), 2.0) > 0  # the emit pass sees its own grid, not the last one built


def test_dispatches_beyond_the_renderer_are_refused():
    """A grid wider than 65 535 tiles of 16 is allowed to the separate passes; a fused or streamed
    dispatch, or a picture of it, would silently do nothing on a renderer with GL's least group count."""
    wide = 16 * int(reflow.Simulation(1, 1).ctx.info["GL_MAX_COMPUTE_WORK_GROUP_COUNT"][0]) + 16
    if wide > 8_000_000:
        pytest.skip("this renderer's work-group count is large enough for any grid")
    sim = reflow.Simulation(wide, 1)
    sim.write(mass=np.ones((1, wide)))
    for change in ("fused", "blocked"):
        with pytest.raises(ValueError, match=rf"pipeline = '{change}' is not allowed for {wide} x 1 cells"):
            sim.set_params(pipeline=change)
    with pytest.raises(ValueError, match=f"a picture of {wide} x 1 pixels is not allowed"):
        sim.render()
    sim.step(2)
    assert sim.params.pipeline == "separate" and sim.total_mass() == wide


def test_an_emitter_of_more_tiles_than_a_row_of_groups_is_whole(monkeypatch):
    """The emit pass numbers its tiles in rows of work-groups (gpu/shaders.py linear_groups)."""
    whole = reflow.Simulation(300, 40)
    added = whole.paint((150, 20), 200.0)
    assert added == pytest.approx(300 * 40 * whole.params.rest_mass, rel=1e-6)
    monkeypatch.setattr(shaders, "MIN_GROUPS_PER_AXIS", 7)  # 3 x 20 tiles: 9 rows of 7, 3 spare groups
    rows = reflow.Simulation(300, 40)
    assert rows.paint((150, 20), 200.0) == added
    np.testing.assert_array_equal(rows.read()["mass"], whole.read()["mass"])


def test_a_cell_mass_read_back_can_be_written_again():
    sim = reflow.Simulation(4, 3)
    sim.write(mass=np.full((3, 4), 1.0e30))  # rounded up in float32
    sim.write(**sim.read())
    with pytest.raises(ValueError, match=r"mass .* every value must lie in \[0, 1.26765e\+30\]"):
        sim.write(mass=np.full((3, 4), 2.0e30))


def test_a_released_simulation_refuses_use(tmp_path):
    sim = reflow.Simulation(8, 6)
    sim.release()
    sim.release()  # a second release is harmless
    uses = [
        lambda: sim.step(1),
        sim.read,
        lambda: sim.write(mass=np.ones((6, 8))),
        sim.render,
        sim.diagnostics,
        lambda: sim.save(tmp_path / "released.npz"),
        lambda: sim.add_source((4, 3), 2.0),
    ]
    for use in uses:
        with pytest.raises(RuntimeError, match=r"Simulation\(8, 6\) was released"):
            use()
    assert not (tmp_path / "released.npz").exists()


def test_a_source_faster_than_max_speed_is_warned_of():
    sim = reflow.Simulation(16, 12)
    with pytest.warns(UserWarning, match=r"velocity = \[2\.0, 0\.0\] is beyond max_speed = 0\.51: the step clamps"):
        sim.add_source((8.0, 6.0), 2.0, velocity=(2.0, 0.0), rate=1.0)
    sim.step(3)
    assert np.abs(sim.read()["velocity"]).max() <= sim.params.max_speed


def test_a_warning_made_an_error_changes_nothing():
    """Under ``warnings.simplefilter("error")`` a call that warns stops, as one that fails does."""
    sim = reflow.Simulation(16, 12)
    sim.add_source((8.0, 6.0), 2.0, rate=1.0)
    wall = np.ones(sim.shape, bool)
    wall[0] = False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UserWarning, match="pressure outruns the step"):
            sim.set_params(stiffness=1e6)
        with pytest.raises(UserWarning, match="is beyond max_speed"):
            sim.add_source((4.0, 6.0), 2.0, velocity=(2.0, 0.0), rate=1.0)
        with pytest.raises(UserWarning, match="now covers no fluid cell"):
            sim.set_obstacles(wall)
    assert sim.params == reflow.Params() and len(sim.emitters) == 1 and not sim.obstacles.any()


def test_an_emitter_with_no_fluid_cell_says_why():
    sim = reflow.Simulation(16, 12)
    solid = np.zeros(sim.shape, bool)
    solid[:, :4] = True
    sim.set_obstacles(solid)
    with pytest.raises(ValueError, match=r"covers no fluid cell of the 16 x 12 grid: obstacles fill all its cells"):
        sim.add_source((1.5, 6.0), 1.0, rate=1.0)
    with pytest.raises(ValueError, match=r"covers no fluid cell of the 16 x 12 grid: it covers no cell"):
        sim.add_sink((40.0, 6.0), 1.0)


def test_a_simulation_is_not_copied_and_lives_in_its_own_thread(rng):
    """A copy would share the GPU buffers; another thread has no current context (its steps did
    nothing, unsaid), but makes simulations of its own on a context of its own."""
    import copy
    import pickle
    import threading

    sim = reflow.Simulation(16, 12)
    sim.add_source((4.0, 6.0), 2.0, velocity=(0.2, 0.0))
    for duplicate in (copy.copy, copy.deepcopy, pickle.dumps):
        with pytest.raises(
            TypeError,
            match=r"Simulation\(16, 12\) is not copied: .*from_snapshot\(sim.snapshot\(\)\), or save\(\) and load\(\), make",
        ):
            duplicate(sim)
    seen = {}

    def elsewhere():
        try:
            sim.step(3)
        except RuntimeError as error:
            seen["error"] = str(error)
        own = reflow.Simulation(16, 12)
        own.add_source((4.0, 6.0), 2.0, velocity=(0.2, 0.0))
        own.step(5)
        seen["mass"] = own.total_mass()

    worker = threading.Thread(target=elsewhere)
    worker.start()
    worker.join()
    assert "was made in another thread: its OpenGL context is current only in the thread" in seen["error"]
    assert sim.step_count == 0
    sim.step(5)
    assert seen["mass"] == sim.total_mass() > 0  # the same step on the worker's own context


def test_a_simulation_collected_unreleased_frees_its_buffers():
    import gc

    import moderngl

    released = reflow.Simulation(8, 8)
    released.release()
    assert repr(released).endswith(", released)")
    for refused in (lambda: released.set_params(dt=0.5), lambda: released.set_brush((1.0, 1.0), 2.0)):
        with pytest.raises(RuntimeError, match=r"Simulation\(8, 8\) was released"):
            refused()
    assert released.params.dt == 1.0 and released.brush is None
    sim = reflow.Simulation(16, 12)
    buffer = sim._motion[0]
    del sim
    gc.collect()
    assert isinstance(buffer.mglo, moderngl.InvalidObject)


def test_a_process_forked_after_opengl_started_is_told_to_spawn():
    """The driver's threads are not forked: a context in the child would hang."""
    import os

    reflow.Simulation(8, 8).step(1)
    child = os.fork()
    if child == 0:  # pragma: no cover - the child's outcome is its exit status
        try:
            reflow.Simulation(8, 8)
        except reflow.GLUnavailableError as error:
            os._exit(3 if "'spawn' or 'forkserver'" in str(error) else 1)
        os._exit(2)
    _, status = os.waitpid(child, 0)
    assert os.waitstatus_to_exitcode(status) == 3


def test_steps_keep_the_step_count_within_its_bound():
    """A checkpoint keeps the step count as an int64, whose bound 2**62 a step must not pass."""
    sim = reflow.Simulation(8, 8)
    sim.step_count = 2**62 - 1
    sim.step(1)
    with pytest.raises(ValueError, match=r"n = 1 is not allowed: expected an integer number of steps from 0 to 0"):
        sim.step(1)
    with pytest.raises(ValueError, match=r"n = 1 is not allowed"):
        sim.timed_step()
    assert sim.step_count == 2**62
    assert reflow.Simulation.from_snapshot(sim.snapshot()).step_count == 2**62


def test_a_masked_array_is_refused_not_read_without_its_mask():
    sim = reflow.Simulation(8, 8)
    masked = np.ma.masked_array(np.ones((8, 8)), mask=np.eye(8))
    with pytest.raises(ValueError, match=r"mass = 'a masked array' is not allowed: .*fill the masked cells first"):
        sim.write(mass=masked)
    assert sim.total_mass() == 0.0


def test_painting_faster_than_the_step_keeps_is_warned_of_as_a_source_is():
    sim = reflow.Simulation(16, 16)
    with pytest.warns(UserWarning, match=r"velocity = \[5.0, 0.0\] is beyond max_speed"):
        sim.paint((8.0, 8.0), 3.0, velocity=(5.0, 0.0))


@pytest.mark.parametrize("pipeline", ["separate", "blocked"])
def test_an_interrupted_step_counts_the_steps_it_finished(rng, pipeline):
    """A KeyboardInterrupt (Ctrl-C, a notebook's interrupt) inside ``step(n)`` leaves the state of
    the steps that finished and the step count of them, so that a checkpoint saved then is true."""
    sim = reflow.Simulation(16, 12, pipeline=pipeline)
    random_state(sim, rng)
    start = sim.snapshot()
    name = "_forces" if pipeline == "separate" else "_whole_steps"
    calls = []
    original = getattr(sim, name)

    def interrupted(*args):
        calls.append(args)
        if len(calls) == 4:
            raise KeyboardInterrupt
        original(*args)

    setattr(sim, name, interrupted)
    with pytest.raises(KeyboardInterrupt):
        sim.step(1000)
    finished = 3 * (1 if pipeline == "separate" else 2)
    assert sim.step_count == finished
    again = reflow.Simulation.from_snapshot(start)
    again.step(finished)
    for field, values in again.read().items():
        np.testing.assert_array_equal(sim.read()[field], values, err_msg=field)


def test_overlapping_emitters_act_in_the_order_they_were_added():
    """A sink added after a source drains the cells they share at once; a source added after a sink
    fills them after it (from an empty grid, the sink takes nothing in the first step)."""
    removed = []
    for order in (("source", "sink"), ("sink", "source")):
        sim = reflow.Simulation(24, 16, gravity=(0.0, 0.0))
        for kind in order:
            if kind == "source":
                sim.add_source((12.0, 8.0), 3.0)
            else:
                sim.add_sink((12.0, 8.0), 2.0)
        sim.step(1)
        removed.append(sim.removed_mass())
        assert sim.total_mass() == pytest.approx(sim.injected_mass() - sim.removed_mass(), rel=1e-6)
    assert removed[0] > 0 and removed[1] == 0
