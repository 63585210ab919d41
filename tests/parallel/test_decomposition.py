"""The slabs: even, covering the grid once, with halos on interior sides only (no mpiexec needed)."""

import itertools

import pytest

from tests.parallel.conftest import require_mpi

require_mpi()  # reflow.parallel imports mpi4py

from reflow.parallel.decomposition import halo_rows, split


def test_halo_is_three_stencil_radii_a_step():
    assert halo_rows(1, 1) == 3
    assert halo_rows(2, 1) == 6
    assert halo_rows(2, 3) == 18


@pytest.mark.parametrize("rows,ranks", [(30, 1), (30, 2), (31, 3), (100, 7)])
def test_slabs_cover_the_grid_once_as_evenly_as_can_be(rows, ranks):
    slabs = split(rows, ranks, 3)
    assert slabs[0].first == 0 and slabs[-1].end == rows
    assert all(a.end == b.first for a, b in itertools.pairwise(slabs))
    sizes = [s.end - s.first for s in slabs]
    assert max(sizes) - min(sizes) <= 1
    assert slabs[0].below == 0 and slabs[-1].above == 0  # the grid's own walls
    assert all(s.below == 3 for s in slabs[1:]) and all(s.above == 3 for s in slabs[:-1])
    for s in slabs:
        assert s.local_rows == s.end - s.first + s.below + s.above
        assert s.owned.stop - s.owned.start == s.end - s.first


def test_a_slab_thinner_than_the_halo_is_refused():
    with pytest.raises(ValueError, match="at least the halo of 6 rows.*at most 5 ranks"):
        split(30, 6, 6)


def test_a_slab_leaves_a_whole_grid_on_its_context_its_own_uniforms():
    """Programs are shared on a context: a slab's origin and halo must not reach a whole grid."""
    import numpy as np

    import reflow
    from reflow.parallel.decomposition import SlabBounds
    from reflow.parallel.slab import Slab

    whole = reflow.Simulation(16, 16)
    whole.write(mass=np.full((16, 16), 0.5))
    whole.add_source((8.0, 2.0), 1.0)
    slab = Slab((16, 32), SlabBounds(first=8, end=24, below=3, above=3), whole.params, whole.ctx)
    slab.write(mass=np.full(slab.shape, 0.5))
    assert slab.total_mass() == 0.5 * 16 * 16  # its owned rows only
    assert whole.total_mass() == 0.5 * 16 * 16
    whole.step()
    assert whole.read()["mass"][:4].sum() > 0.5 * 16 * 4  # the source fed the rows it covers
