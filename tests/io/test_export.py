"""Data frames: .npz round trips, .vti read back by VTK itself, the .pvd series, failed writes."""

from xml.etree import ElementTree

import numpy as np
import pytest
import vtk
from vtk.util.numpy_support import vtk_to_numpy

import reflow
from reflow.io import NpzFrames, VtkFrames, export
from reflow.io import upscale as export_upscale
from reflow.render import fields
from reflow.render.fields import FIELDS
from tests.conftest import random_state

W, H = 9, 6  # not square, so that a swapped axis shows


@pytest.fixture
def sim(rng):
    sim = reflow.Simulation(W, H)
    random_state(sim, rng, fill=0.8, solid_fraction=0.1)
    return sim


def expected_fields(sim):
    return fields.compute(sim.read(), FIELDS, sim.params, sim.obstacles)


def leftovers(folder):
    """Temporary files an atomic write left behind."""
    return [p.name for p in folder.iterdir() if p.name.startswith(".")]


def test_npz_frames_round_trip(sim, tmp_path):
    folder = tmp_path / "frames"
    expected = []
    with NpzFrames(folder, fields=FIELDS) as frames:
        for _ in range(3):
            expected.append((sim.step_count, sim.time, sim.read(), expected_fields(sim)))
            frames.write(sim)
            sim.step(2)
    assert sorted(p.name for p in folder.iterdir()) == ["frame_00000.npz", "frame_00001.npz", "frame_00002.npz"]
    for index, (step, time, state, derived) in enumerate(expected):
        with np.load(folder / f"frame_{index:05d}.npz") as frame:
            assert sorted(frame.files) == sorted([*FIELDS, "step", "time"])
            assert frame["step"] == step and frame["time"] == time
            for name in fields.STATE_FIELDS:
                assert frame[name].dtype == state[name].dtype
                np.testing.assert_array_equal(frame[name], state[name])
            for name in fields.DERIVED_FIELDS:
                np.testing.assert_array_equal(frame[name], derived[name])


def test_npz_default_fields(sim, tmp_path):
    with NpzFrames(tmp_path) as frames:
        path = frames.write(sim)
    assert path == tmp_path / "frame_00000.npz"
    with np.load(path) as frame:
        assert sorted(frame.files) == ["colour", "mass", "step", "time", "velocity"]


def read_vti(path):
    reader = vtk.vtkXMLImageDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    return reader.GetOutput()


def cell_array(image, name):
    """A cell array of a .vti back in reflow's [y, x] order (VTK stores x fastest)."""
    values = vtk_to_numpy(image.GetCellData().GetArray(name))
    return values.reshape(H, W, -1) if values.ndim == 2 else values.reshape(H, W)


def read_pvd(folder):
    root = ElementTree.parse(folder / "reflow.pvd").getroot()
    assert root.get("type") == "Collection"
    return [(d.get("file"), float(d.get("timestep"))) for d in root.iter("DataSet")]


def test_vti_frames_read_back_with_vtk(sim, tmp_path):
    solid = sim.obstacles
    solid[4, 7] = False
    sim.set_obstacles(solid)
    mass = np.where(solid, 0.0, 0.5)
    mass[4, 7] = 3.0  # [y, x]: one cell to find
    sim.write(mass=mass)
    folder = tmp_path / "vtk"
    written = []
    with VtkFrames(folder, fields=FIELDS) as frames:
        for index in range(3):
            expected = expected_fields(sim)
            frames.write(sim)
            written.append((f"frame_{index:05d}.vti", sim.time))
            assert read_pvd(folder) == written  # valid after every frame
            image = read_vti(folder / written[-1][0])
            assert image.GetDimensions() == (W + 1, H + 1, 1)  # points; one cell a grid cell
            assert image.GetNumberOfCells() == W * H
            assert image.GetOrigin() == (0.0, 0.0, 0.0) and image.GetSpacing()[:2] == (1.0, 1.0)
            for name, field in expected.items():
                got = cell_array(image, name)
                if field.ndim == 3 and field.shape[-1] == 2:  # (x, y) vectors: z = 0
                    np.testing.assert_array_equal(got[..., 2], 0.0)
                    got = got[..., :2]
                np.testing.assert_array_equal(got, field.astype(got.dtype), err_msg=name)
            if index == 0:
                masses = image.GetCellData().GetArray("mass")
                assert masses.GetValue(image.ComputeCellId([7, 4, 0])) == 3.0  # VTK's (i, j) is reflow's [y, x]
                cell = image.GetCell(image.ComputeCellId([7, 4, 0]))
                assert cell.GetBounds()[:4] == (7.0, 8.0, 4.0, 5.0)  # in grid coordinates
            sim.step(3)
    assert [t for _, t in written] == [0.0, 3.0, 6.0]


def test_a_resumed_series_keeps_the_frames_before_its_first_by_number(sim, tmp_path):
    """Frame numbers outgrow their five digits: frame_99999 comes before frame_100001."""
    with VtkFrames(tmp_path, ("mass",), first=99_998) as frames:
        for _ in range(4):
            frames.write(sim)
            sim.step(1)
    assert [name for name, _ in read_pvd(tmp_path)][-1] == "frame_100001.vti"
    with VtkFrames(tmp_path, ("mass",), first=100_001) as frames:
        frames.write(sim)
    assert [name for name, _ in read_pvd(tmp_path)] == [
        "frame_99998.vti",
        "frame_99999.vti",
        "frame_100000.vti",
        "frame_100001.vti",
    ]


def test_a_damaged_series_is_refused_to_a_resumed_run_and_kept(sim, tmp_path):
    """Rewritten from a damaged .pvd, a resumed series would lose its earlier frames."""
    with VtkFrames(tmp_path, ("mass",)) as frames:
        for _ in range(3):
            frames.write(sim)
    series = tmp_path / "reflow.pvd"
    series.write_bytes(series.read_bytes()[:150])
    damaged = series.read_bytes()
    with pytest.raises(
        ValueError, match=r"folder = .* is not allowed: its reflow.pvd cannot be read \(.*repair or remove it"
    ):
        VtkFrames(tmp_path, ("mass",), first=2)
    assert series.read_bytes() == damaged
    with VtkFrames(tmp_path, ("mass",)) as frames:  # a new run from frame 0 replaces it
        frames.write(sim)
    assert read_pvd(tmp_path) == [("frame_00000.vti", 0.0)]


@pytest.mark.parametrize("writer", [NpzFrames, VtkFrames])
@pytest.mark.parametrize("names", [("mass", "curl"), "Mass", ()])
def test_bad_field_names_are_refused_before_anything_is_written(tmp_path, writer, names):
    previous = tmp_path / f"frame_00000{writer.suffix}"
    previous.write_bytes(b"an earlier run")
    with pytest.raises(ValueError) as error:
        writer(tmp_path, fields=names)
    message = str(error.value)
    assert message.startswith("fields = ") and ", ".join(FIELDS) in message
    assert previous.read_bytes() == b"an earlier run"


@pytest.mark.parametrize("writer", [NpzFrames, VtkFrames])
def test_a_file_in_the_way_of_the_frames_folder_is_named(tmp_path, writer):
    (tmp_path / "frames").write_text("kept")
    with (
        pytest.raises(ValueError, match="folder = .*frames' is not allowed: a file is in the way"),
        writer(tmp_path / "frames"),
    ):
        pass
    assert (tmp_path / "frames").read_text() == "kept"


def test_failed_npz_write_keeps_the_previous_file(sim, tmp_path, monkeypatch):
    previous = tmp_path / "frame_00001.npz"
    previous.write_bytes(b"an earlier run")
    real = np.savez_compressed

    def half_then_fail(file, **arrays):
        file.write(b"PK half a zip")
        raise OSError("no space left on device")

    with NpzFrames(tmp_path, first=1) as frames:
        monkeypatch.setattr(np, "savez_compressed", half_then_fail)
        with pytest.raises(OSError, match="no space"):
            frames.write(sim)
        assert previous.read_bytes() == b"an earlier run" and not leftovers(tmp_path)
        monkeypatch.setattr(np, "savez_compressed", real)
        sim.step()
        assert frames.write(sim) == previous  # the failed frame is written again
    with np.load(previous) as frame:
        assert frame["step"] == 1


def test_failed_vti_or_pvd_write_keeps_the_previous_files(sim, tmp_path, monkeypatch):
    with VtkFrames(tmp_path, fields=("mass", "velocity")) as frames:
        frames.write(sim)
        sim.step()
        frames.write(sim)
        before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

        def half_then_fail(path, **options):
            with open(path + ".vti", "wb") as file:
                file.write(b'<?xml version="1.0"?><VTKFile')
            raise OSError("no space left on device")

        with monkeypatch.context() as patch:
            patch.setattr(export, "imageToVTK", half_then_fail)
            with pytest.raises(OSError, match="no space"):
                frames.write(sim)
        assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before

        class FailingGroup(export.VtkGroup):
            def save(self):
                self.xml.stream.write(b"<Collection")
                self.xml.stream.close()
                raise OSError("no space left on device")

        with monkeypatch.context() as patch:
            patch.setattr(export, "VtkGroup", FailingGroup)
            with pytest.raises(OSError, match="no space"):
                frames.write(sim)
        assert read_pvd(tmp_path) == [("frame_00000.vti", 0.0), ("frame_00001.vti", 1.0)] and not leftovers(tmp_path)
        sim.step()
        frames.write(sim)
    assert read_pvd(tmp_path) == [("frame_00000.vti", 0.0), ("frame_00001.vti", 1.0), ("frame_00002.vti", 2.0)]
    assert cell_array(read_vti(tmp_path / "frame_00002.vti"), "mass").shape == (H, W)


D = 5  # a 3D grid of W x H x D, every side different


@pytest.fixture
def sim3d(rng):
    sim = reflow.Simulation(W, H, D)
    random_state(sim, rng, fill=0.8, solid_fraction=0.1)
    return sim


def test_vti_frames_in_3d_read_back_with_vtk(sim3d, tmp_path):
    mass = np.where(sim3d.obstacles, 0.0, 0.5)
    solid = sim3d.obstacles
    solid[3, 4, 7] = False
    sim3d.set_obstacles(solid)
    mass[3, 4, 7] = 3.0  # [z, y, x]: one cell to find
    sim3d.write(mass=mass)
    names = export.FIELDS_3D
    expected = fields.compute(sim3d.read(), names, sim3d.params, sim3d.obstacles)
    with VtkFrames(tmp_path, fields=names) as frames:
        frames.write(sim3d)
    image = read_vti(tmp_path / "frame_00000.vti")
    assert image.GetDimensions() == (W + 1, H + 1, D + 1)  # points; one cell a voxel
    assert image.GetNumberOfCells() == W * H * D
    assert image.GetOrigin() == (0.0, 0.0, 0.0) and image.GetSpacing() == (1.0, 1.0, 1.0)
    for name, field in expected.items():
        values = vtk_to_numpy(image.GetCellData().GetArray(name))
        got = values.reshape(D, H, W, -1) if values.ndim == 2 else values.reshape(D, H, W)
        np.testing.assert_array_equal(got, field.astype(got.dtype), err_msg=name)  # velocity: all 3 components
    cell_id = image.ComputeCellId([7, 4, 3])  # VTK's (i, j, k) is reflow's [z, y, x] reversed
    assert image.GetCellData().GetArray("mass").GetValue(cell_id) == 3.0
    assert image.GetCell(cell_id).GetBounds() == (7.0, 8.0, 4.0, 5.0, 3.0, 4.0)
    assert read_pvd(tmp_path) == [("frame_00000.vti", 0.0)]


def test_npz_frames_in_3d(sim3d, tmp_path):
    state = sim3d.read()
    with NpzFrames(tmp_path, fields=("mass", "velocity", "solid")) as frames:
        path = frames.write(sim3d)
    with np.load(path) as frame:
        assert frame["velocity"].shape == (D, H, W, 3) and frame["solid"].shape == (D, H, W)
        np.testing.assert_array_equal(frame["velocity"], state["velocity"])
        np.testing.assert_array_equal(frame["solid"], sim3d.obstacles)


@pytest.mark.parametrize("writer", [NpzFrames, VtkFrames])
def test_2d_only_fields_are_refused_in_3d(sim3d, tmp_path, writer):
    message = "fields = 'vorticity' is not allowed: a 3D simulation has the fields"
    with writer(tmp_path, fields=("mass", "vorticity")) as frames, pytest.raises(ValueError, match=message):
        frames.write(sim3d)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("scale", [0, -1, 1.5, True])
def test_upscale_takes_a_whole_factor(scale):
    with pytest.raises(ValueError, match=f"scale = {scale!r} is not allowed: expected an integer >= 1"):
        export_upscale(np.zeros((2, 3, 3), np.uint8), scale)
    assert export_upscale(np.zeros((2, 3, 3), np.uint8), 2).shape == (4, 6, 3)


@pytest.mark.parametrize("first", [-1, 1.5, True])
def test_the_first_frame_number_is_a_whole_number(tmp_path, first):
    with pytest.raises(ValueError, match=f"first = {first!r} is not allowed"):
        NpzFrames(tmp_path / "f", ("mass",), first=first)


@pytest.mark.parametrize("writer", [NpzFrames, VtkFrames])
def test_a_new_series_replaces_an_earlier_runs_later_frames(sim, tmp_path, writer):
    """Once a run has written its first frame into a folder, the earlier run's later frames go: a
    sequence that mixed them played another run's ending. Before it, nothing goes, and the frames
    of the other format (npz and vti may share a folder) stay."""
    suffix, other = writer.suffix, ".vti" if writer is NpzFrames else ".npz"
    names = lambda: sorted(p.name for p in tmp_path.glob("frame_*"))
    with writer(tmp_path, ("mass",)) as frames:
        for _ in range(6):
            frames.write(sim)
    (tmp_path / f"frame_00009{other}").write_bytes(b"a frame of the other series")
    with writer(tmp_path, ("mass",)) as frames:
        assert len(names()) == 7
        frames.write(sim)
        frames.write(sim)
        frames.write(sim)
        frames.write(sim)
    assert names() == [f"frame_0000{i}{suffix}" for i in range(4)] + [f"frame_00009{other}"]
    with writer(tmp_path, ("mass",), first=1) as frames:  # a resumed run continues after frame 0
        frames.write(sim)
    assert names() == [f"frame_00000{suffix}", f"frame_00001{suffix}", f"frame_00009{other}"]
    if writer is VtkFrames:
        assert [name for name, _ in read_pvd(tmp_path)] == ["frame_00000.vti", "frame_00001.vti"]


def test_a_resumed_series_counts_the_frames_of_its_step_or_before_and_passes_a_stray_array(sim, tmp_path):
    with NpzFrames(tmp_path, ("mass",)) as frames:
        for _ in range(3):
            sim.step(2)
            frames.write(sim)  # steps 2, 4, 6: frames 0, 1, 2
    np.save(tmp_path / "frame_00007.npy", np.zeros(3))
    (tmp_path / "frame_00007.npy").rename(tmp_path / "frame_00007.npz")  # an array named as a frame
    sim.step_count = 4
    assert NpzFrames.resumed(tmp_path, sim, every=2) == (2, False)  # after frame 1, of step 4
    sim.step_count = 10
    assert NpzFrames.resumed(tmp_path, sim, every=2) == (3, True)  # the frame of step 8 is missing
    sim.step_count = 0
    assert NpzFrames.resumed(tmp_path, sim, every=2) == (0, False)
