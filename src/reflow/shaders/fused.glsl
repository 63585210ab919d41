// Fused step: density, forces and reintegration in one dispatch. Each work-group copies
// a tile of the state, with a halo of one stencil radius per stage, into shared memory,
// then runs the stages of step.glsl over shrinking regions of it, so that the state is
// read from and written to global memory once a step.
#include "include/grid.glsl"
#include "include/layout.glsl"

#define TILE 16  // the work-group's side (include/grid.glsl)
#if DENSITY_ESTIMATOR_KERNEL
#define HALO (3 * STENCIL_RADIUS)
#else
#define HALO (2 * STENCIL_RADIUS)
#endif
#define SPAN (TILE + 2 * HALO)

// Shared memory is scarce (32 KiB is all GL promises): two vec4s a cell, obstacles as bits,
// and the forces stage writes its velocities over the tile's own once all have read it.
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
const int FORCES_SIDE = TILE + 2 * STENCIL_RADIUS;  // the forces stage's region
const int FORCES_PER_THREAD = (FORCES_SIDE * FORCES_SIDE + THREADS - 1) / THREADS;

int region_size(int margin) { return (SPAN - 2 * margin) * (SPAN - 2 * margin); }

ivec2 region_cell(int i, int margin) {
    int side = SPAN - 2 * margin;
    return tile_origin + margin + ivec2(i % side, i / side);
}

void main() {
    tile_origin = ivec2(gl_WorkGroupID.xy) * TILE - HALO;
    int lane = int(gl_LocalInvocationIndex);
    for (int i = lane; i < (SPAN * SPAN + 31) / 32; i += THREADS) tile_solid[i] = 0u;
    barrier();
    for (int i = lane; i < region_size(0); i += THREADS) {
        ivec2 cell = region_cell(i, 0);
        Cell c = in_domain(cell) ? load_cell(cell) : EMPTY_CELL;
        int t = tile_index(cell);
        tile_motion[t] = vec4(c.offset, c.velocity);
        tile_matter[t] = vec4(c.mass, c.colour);
        if (is_solid(cell)) atomicOr(tile_solid[t / 32], 1u << uint(t % 32));
    }
    barrier();
#if DENSITY_ESTIMATOR_KERNEL
    for (int i = lane; i < region_size(STENCIL_RADIUS); i += THREADS) {
        ivec2 cell = region_cell(i, STENCIL_RADIUS);
        Cell me = state_at(cell);
        tile_density[tile_index(cell)] = me.mass > 0.0 ? sph_density(cell, me) : 0.0;
    }
    barrier();
#endif
    vec2 velocities[FORCES_PER_THREAD];
    for (int k = 0; k < FORCES_PER_THREAD; k++) {
        int i = lane + k * THREADS;
        if (i >= region_size(HALO - STENCIL_RADIUS)) break;
        ivec2 cell = region_cell(i, HALO - STENCIL_RADIUS);
        Cell me = state_at(cell);
        velocities[k] = me.mass > 0.0 ? forces_velocity(cell, me) : vec2(0.0);
    }
    barrier();
    for (int k = 0; k < FORCES_PER_THREAD; k++) {
        int i = lane + k * THREADS;
        if (i >= region_size(HALO - STENCIL_RADIUS)) break;
        tile_motion[tile_index(region_cell(i, HALO - STENCIL_RADIUS))].zw = velocities[k];
    }
    barrier();
    ivec2 cell = tile_origin + HALO + ivec2(gl_LocalInvocationID.xy);
    if (in_domain(cell)) store_cell(cell, gather(cell));
}
