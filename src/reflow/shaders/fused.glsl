// Fused step: density, forces and reintegration of up to BLOCK_STEPS whole steps in one
// dispatch (1 for the "fused" pipeline; 2, temporal blocking, for "blocked"). Each
// work-group copies a tile of the state with a halo of BLOCK_STEPS steps' stencils into
// shared memory and runs the stages of step.glsl over it, step after step, each over a
// region one step's halo smaller than the last, so that the state is read from and written
// to global memory once a dispatch. The price is the halo's cells, computed by every tile
// that holds them. BLOCK_STEPS comes from the host (sim/simulation.py), block_steps (the
// steps of this dispatch, fewer for an odd remainder or when sources must run between
// steps) is a uniform; a dispatch of fewer steps starts from a smaller region of the tile.
#define FUSED_PASS
#include "include/grid.glsl"
#include "include/layout.glsl"

#define TILE FUSED_TILE  // the work-group's side
layout(local_size_x = TILE, local_size_y = TILE) in;
#define HALO (BLOCK_STEPS * STEP_HALO)
#define SPAN (TILE + 2 * HALO)

uniform int block_steps;  // 1 ... BLOCK_STEPS

// Shared memory is scarce (32 KiB is all GL promises): two vec4s a cell, obstacles as bits;
// each stage writes its results over the tile once every invocation has read what it needs
// (28 KiB for R = 1 and two steps).
shared vec4 tile_motion[SPAN * SPAN];  // offset, velocity
shared vec4 tile_matter[SPAN * SPAN];  // mass, colour
shared uint tile_solid[(SPAN * SPAN + 31) / 32];
#if DENSITY_ESTIMATOR_KERNEL
shared float tile_density[SPAN * SPAN];
#endif

ivec2 tile_origin;  // the global cell at the tile's corner

int tile_index(ivec2 cell) {
    ivec2 local = cell - tile_origin;
    return local.y * SPAN + local.x;
}

Cell state_at(ivec2 cell) {
    int i = tile_index(cell);
    return Cell(tile_motion[i].xy, tile_motion[i].zw, tile_matter[i].x, tile_matter[i].yzw);
}

bool solid_at(ivec2 cell) {
    int i = tile_index(cell);
    return (tile_solid[i / 32] & (1u << uint(i % 32))) != 0u;
}

float density_at(ivec2 cell) {
#if DENSITY_ESTIMATOR_KERNEL
    return tile_density[tile_index(cell)];
#else
    return tile_matter[tile_index(cell)].x;
#endif
}

// After the forces stage the tile holds the new velocities.
Cell moved_at(ivec2 cell) { return state_at(cell); }

#include "include/step.glsl"

// The region of the tile at least `margin` cells from its edge, shared out among the
// invocations: cell i of it, and how many there are.
const int THREADS = TILE * TILE;

int region_size(int margin) { return (SPAN - 2 * margin) * (SPAN - 2 * margin); }

ivec2 region_cell(int i, int margin) {
    int side = SPAN - 2 * margin;
    return tile_origin + margin + ivec2(i % side, i / side);
}

// Cells an invocation holds in registers between a stage and its write-back: at most those
// of the first step's forces region and of its gather region.
const int FORCES_SIDE = SPAN - 2 * (STEP_HALO - STENCIL_RADIUS);
const int FORCES_PER_THREAD = (FORCES_SIDE * FORCES_SIDE + THREADS - 1) / THREADS;
const int GATHER_SIDE = SPAN - 2 * STEP_HALO;
const int GATHER_PER_THREAD = (GATHER_SIDE * GATHER_SIDE + THREADS - 1) / THREADS;

// The density (if its own stage) and forces stages of the step whose state fills the region
// `start` cells from the tile's edge; the forces stage leaves its velocities in the tile.
void density_and_forces(int start) {
    int lane = int(gl_LocalInvocationIndex);
#if DENSITY_ESTIMATOR_KERNEL
    for (int i = lane; i < region_size(start + STENCIL_RADIUS); i += THREADS) {
        ivec2 cell = region_cell(i, start + STENCIL_RADIUS);
        Cell me = state_at(cell);
        tile_density[tile_index(cell)] = me.mass > 0.0 ? sph_density(cell, me) : 0.0;
    }
    barrier();
#endif
    int margin = start + STEP_HALO - STENCIL_RADIUS;
    vec2 velocities[FORCES_PER_THREAD];
    for (int k = 0; k < FORCES_PER_THREAD; k++) {
        int i = lane + k * THREADS;
        if (i >= region_size(margin)) break;
        ivec2 cell = region_cell(i, margin);
        Cell me = state_at(cell);
        velocities[k] = me.mass > 0.0 ? forces_velocity(cell, me) : vec2(0.0);
    }
    barrier();
    for (int k = 0; k < FORCES_PER_THREAD; k++) {
        int i = lane + k * THREADS;
        if (i >= region_size(margin)) break;
        tile_motion[tile_index(region_cell(i, margin))].zw = velocities[k];
    }
    barrier();
}

// Reintegration into the tile: the next step's state over the region `margin` cells from the
// tile's edge, as storage would keep it. Cells outside the grid stay empty, as state_at is
// there in the other pipelines.
void gather_into_tile(int margin) {
    int lane = int(gl_LocalInvocationIndex);
    Cell gathered[GATHER_PER_THREAD];
    for (int k = 0; k < GATHER_PER_THREAD; k++) {
        int i = lane + k * THREADS;
        if (i >= region_size(margin)) break;
        ivec2 cell = region_cell(i, margin);
        gathered[k] = in_domain(cell) ? as_stored(gather(cell)) : EMPTY_CELL;
    }
    barrier();
    for (int k = 0; k < GATHER_PER_THREAD; k++) {
        int i = lane + k * THREADS;
        if (i >= region_size(margin)) break;
        int t = tile_index(region_cell(i, margin));
        tile_motion[t] = vec4(gathered[k].offset, gathered[k].velocity);
        tile_matter[t] = vec4(gathered[k].mass, gathered[k].colour);
    }
    barrier();
}

void main() {
    tile_origin = ivec2(gl_WorkGroupID.xy) * TILE - HALO;
    int lane = int(gl_LocalInvocationIndex);
    int first_step = BLOCK_STEPS - block_steps;
    for (int i = lane; i < (SPAN * SPAN + 31) / 32; i += THREADS) tile_solid[i] = 0u;
    barrier();
    for (int i = lane; i < region_size(first_step * STEP_HALO); i += THREADS) {
        ivec2 cell = region_cell(i, first_step * STEP_HALO);
        Cell c = in_domain(cell) ? load_cell(cell) : EMPTY_CELL;
        int t = tile_index(cell);
        tile_motion[t] = vec4(c.offset, c.velocity);
        tile_matter[t] = vec4(c.mass, c.colour);
        if (is_solid(cell)) atomicOr(tile_solid[t / 32], 1u << uint(t % 32));
    }
    barrier();
    for (int s = first_step; s < BLOCK_STEPS; s++) {
        density_and_forces(s * STEP_HALO);
        if (s < BLOCK_STEPS - 1) gather_into_tile((s + 1) * STEP_HALO);
    }
    // the last step's gather, over the tile itself, goes to global memory
    ivec2 cell = tile_origin + HALO + ivec2(gl_LocalInvocationID.xy);
    if (in_domain(cell)) store_cell(cell, gather(cell));
}
