"""reflow bench: its JSON has every documented field, and every variant is the same physics."""

import json

import numpy as np
import pytest

import reflow
from reflow.bench import VARIANTS
from reflow.bench.fragment import FragmentPipeline
from reflow.bench.measure import (
    FILL_BATCH,
    FILL_TARGET,
    FRAGMENT_VARIANTS,
    TIMED_SECONDS,
    WALL_MARGIN,
    copy_bandwidth,
    fill,
    measure,
    queued_gpu_seconds,
)
from reflow.bench.report import ABOVE_WALL, ABOVE_WALL_NOTE, compare, markdown, table
from reflow.cli import main
from reflow.sim import reference
from tests.conftest import random_state
from tests.sim.test_reference import PACKED_TOLERANCE, TOLERANCE, decoded_state

RESULT_FIELDS = {
    "case",
    "variant",
    "width",
    "height",
    "cells",
    "steps",
    "seconds",
    "steps_per_second",
    "cells_per_second",
    "gpu_ms",
    "gpu_ms_per_step",
    "host_efficiency",
    "gpu_time_above_wall",
    "bytes_per_cell_step",
    "achieved_gbps",
    "copy_gbps",
    "bandwidth_fraction",
    "filled_fraction",
    "fill_steps",
    "fill_seconds",
    "fill_fraction",
    "memory_bytes_per_cell",
    "depth",
}


def test_bench_json_has_every_field(capsys):
    assert main(["bench", "--sizes", "64x64", "--steps", "20", "--fill-seconds", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) >= {
        "device",
        "gpu_timer",
        "copy_gbps",
        "copy_bytes",
        "steps",
        "fill_target",
        "fill_seconds_cap",
        "skipped_sizes",
        "skipped_runs",
        "largest_grid",
        "results",
    }
    assert report["device"]["renderer"] == reflow.Simulation(1, 1).ctx.info["GL_RENDERER"]
    assert report["copy_gbps"] > 0 and report["largest_grid"] == [64, 64]
    assert {r["case"] for r in report["results"]} == {"thesis", "full"}
    for r in report["results"]:
        assert set(r) == RESULT_FIELDS
        assert r["steps"] % 20 == 0 and r["cells"] == 64 * 64 and r["steps_per_second"] > 0
        assert r["seconds"] >= TIMED_SECONDS and r["gpu_ms_per_step"] > 0 and r["host_efficiency"] > 0
        assert set(r["gpu_ms"]) >= {"forces", "reintegrate"} and r["bytes_per_cell_step"] > 0
        assert r["gpu_time_above_wall"] == (r["gpu_ms_per_step"] > (1 + WALL_MARGIN) * 1e3 / r["steps_per_second"])
    assert report["fill_target"] == FILL_TARGET and report["fill_seconds_cap"] == 1.0
    thesis, full = (next(r for r in report["results"] if r["case"] == case) for case in ("thesis", "full"))
    # 64x64 does not fill in a second on every renderer: then the cap is what stopped it
    assert thesis["fill_steps"] > 0 and thesis["fill_steps"] % FILL_BATCH == 0
    assert thesis["fill_fraction"] >= FILL_TARGET or thesis["fill_seconds"] >= 1.0
    assert full["fill_steps"] == 0 and full["fill_seconds"] == 0.0 and full["fill_fraction"] == 1.0
    assert all(r["depth"] is None for r in report["results"])
    assert "| thesis | default | 64x64 |" in markdown(report)


def test_bench_3d_json(capsys):
    argv = ["bench", "--3d", "--sizes", "16x12x10", "--steps", "5", "--fill-seconds", "1", "--variants", "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["largest_grid"] == [16, 12, 10]
    # the 2D-only pipelines (fused, blocked, fragment) are left out
    assert {r["variant"] for r in report["results"]} == {"default", "stencil-2", "cell-density", "packed"}
    for r in report["results"]:
        assert set(r) == RESULT_FIELDS and r["depth"] == 10 and r["cells"] == 16 * 12 * 10
        assert r["steps_per_second"] > 0 and r["bytes_per_cell_step"] > 0
    packed = next(r for r in report["results"] if r["variant"] == "packed" and r["case"] == "full")
    assert packed["memory_bytes_per_cell"] <= 48  # the 3D issue's bound on GPU memory a voxel


def test_bench_3d_refuses_2d_sizes(capsys):
    assert main(["bench", "--3d", "--sizes", "64x64"]) == 2
    assert "sizes = 64x64 is not allowed with --3d: give WxHxD" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["--sizes", "8x8x8", "--variants", "fused"],
        ["--sizes", "8x8", "--case", "thesis", "--variants", "thesis-fragment"],
    ],
)
def test_bench_refuses_a_request_with_nothing_to_run(capsys, argv):
    assert main(["bench", "--quiet", *argv]) == 2
    assert "nothing would run" in capsys.readouterr().err


def test_thesis_case_is_timed_on_the_filled_domain():
    ctx = reflow.Simulation(1, 1).ctx
    filled = fill((32, 24), ctx, max_seconds=120.0)
    assert filled.fraction >= FILL_TARGET and filled.steps > 0
    copy_gbps = copy_bandwidth(ctx, 1 << 20)[0]
    for variant in ("default", "fused-packed"):  # every variant starts from the one filled state
        r = measure("thesis", variant, (32, 24), 20, ctx, copy_gbps, filled).as_dict()
        assert (r["fill_steps"], r["fill_fraction"]) == (filled.steps, filled.fraction)
        assert r["filled_fraction"] > 0.9  # the sources keep it full while it is timed


def test_filling_stops_at_its_cap():
    ctx = reflow.Simulation(1, 1).ctx
    assert fill((256, 192), ctx, max_seconds=0.0).steps == 0
    capped = fill((256, 192), ctx, max_seconds=0.5)
    assert 0 < capped.fraction < FILL_TARGET and capped.seconds >= 0.5


def test_sizes_that_do_not_fit_are_skipped(capsys):
    assert main(["bench", "--sizes", "32x32", "60000x60000", "--steps", "5", "--case", "full", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["skipped_sizes"] == ["60000x60000"] and len(report["results"]) == 1


def test_queued_gpu_seconds_runs_the_work_it_times():
    timed, plain = reflow.Simulation(32, 32), reflow.Simulation(32, 32)
    mass = np.random.default_rng(0).uniform(0.5, 1.5, timed.shape)
    for sim in (timed, plain):
        sim.write(mass=mass)
    seconds = queued_gpu_seconds(timed.ctx, lambda: timed.step(3), submit_seconds=1e-3)
    if seconds is None:  # a renderer whose compute work is not timed by queries: nothing ran
        assert timed.step_count == 0
        return
    plain.step(3)
    assert seconds > 0 and (timed.read()["mass"] == plain.read()["mass"]).all()


def test_gpu_time_above_the_wall_clock_is_marked():
    run = {"case": "full", "variant": "default", "width": 8, "height": 8, "depth": 8, "steps_per_second": 100.0}
    run |= {"cells_per_second": 5e4, "bytes_per_cell_step": 236, "achieved_gbps": 1.0, "bandwidth_fraction": 0.1}
    report = {"device": {"renderer": "A", "vendor": "V", "version": "4.3", "software": False}, "gpu_timer": "t"}
    report |= {"copy_gbps": 10.0, "copy_bytes": 1 << 20, "steps": 20, "skipped_runs": []}
    honest = run | {"gpu_ms_per_step": 9.0, "host_efficiency": 0.9, "gpu_time_above_wall": False}
    inflated = run | {"gpu_ms_per_step": 300.0, "host_efficiency": 30.0, "gpu_time_above_wall": True}
    for render in (table, markdown):
        assert ABOVE_WALL not in render(report | {"results": [honest]})
        assert ABOVE_WALL_NOTE not in render(report | {"results": [honest]})
        marked = render(report | {"results": [honest, inflated]})
        assert f"300.000{ABOVE_WALL}" in marked and "9.000 " in marked and ABOVE_WALL_NOTE in marked


def test_comparisons_refuse_other_renderers():
    report = {"device": {"renderer": "A"}, "results": []}
    with pytest.raises(ValueError, match="different renderers"):
        compare(report, {"device": {"renderer": "B"}, "results": []})


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_variant_matches_the_reference(rng, variant):
    sim = reflow.Simulation(33, 27, **VARIANTS[variant])
    state = decoded_state(sim, random_state(sim, rng).solid)
    expected = reference.step(state, sim.params)
    if variant in FRAGMENT_VARIANTS:
        fragments = FragmentPipeline(sim)
        fragments.step()
        motion, matter = fragments.read()
        got = {"mass": matter[..., 0], "velocity": motion[..., 2:4]}
        fragments.release()
    else:
        sim.step()
        got = sim.read()
    packed = sim.params.storage == "packed"
    np.testing.assert_allclose(
        got["mass"], expected.mass, rtol=0, atol=PACKED_TOLERANCE["mass"] if packed else 2 * TOLERANCE
    )
    np.testing.assert_allclose(
        got["velocity"], expected.velocity, rtol=0, atol=PACKED_TOLERANCE["velocity"] if packed else TOLERANCE
    )


def test_bench_runs_the_variants_and_sizes_named_once_each(capsys):
    argv = ["bench", "--sizes", "24x24", "24X24", "--steps", "3", "--case", "full", "--json"]
    assert main([*argv, "--variants", "packed", "default", "packed"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [r["variant"] for r in report["results"]] == ["packed", "default"]


def test_bench_refuses_an_unknown_variant(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "--variants", "turbo"])
    assert exit_.value.code == 2
    assert "invalid choice: 'turbo'" in capsys.readouterr().err


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--compare", "old.json"], "compare = 'old.json' is not allowed: not the JSON of `reflow bench --json`"),
        (["--compare", "missing.json"], "compare = 'missing.json' is not allowed: not a readable bench JSON"),
        (
            ["--markdown", "old.json/b.md"],
            "markdown = 'old.json/b.md' is not allowed: a file is in the way: 'old.json'",
        ),
        (["--plot", "b.jpg"], "plot = 'b.jpg' is not allowed: expected a .png file"),
    ],
)
def test_bench_refuses_its_outputs_before_it_runs(tmp_path, monkeypatch, capsys, extra, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "old.json").write_text("[1, 2]")
    monkeypatch.setattr("reflow.bench.run", lambda *a, **k: pytest.fail("the benchmark ran"))
    assert main(["bench", "--sizes", "16x16", "--steps", "2", "--quiet", *extra]) == 2
    assert message in capsys.readouterr().err


def test_the_fragment_pipeline_reports_the_fluid_it_stepped():
    """It steps textures of its own, not the Simulation it was made from: its filled fraction is
    of those (a box full of fluid at half the rest density settles under gravity into its lower
    half, as in the compute step)."""
    from reflow.bench.fragment import FragmentPipeline
    from reflow.bench.measure import filled_after

    made, twin = (reflow.Simulation(32, 24, stencil_radius=2) for _ in range(2))
    for sim in (made, twin):
        sim.write(mass=np.full((24, 32), 0.5))
    pipeline = FragmentPipeline(made)
    pipeline.step(600)
    twin.step(600)
    assert filled_after(made) == 1.0 and filled_after(pipeline) < 1.0
    assert filled_after(pipeline) == pytest.approx(filled_after(twin), abs=0.05)
    pipeline.release()
