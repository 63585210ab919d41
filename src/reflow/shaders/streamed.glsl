// Streamed step (the "streamed" pipeline, 2D): density, forces and reintegration of a whole step
// in one dispatch, the state read from and written to global memory once. Each work-group is a
// strip of STREAM_LANES columns (x) that marches up `strip_rows` rows (y), one row an iteration:
// lane l loads its column's next cell into a ring of rows in shared memory, and then runs the
// three stages of column.glsl one plane each, each stage a few rows behind the one it reads. So
// a lane keeps its column's partial sums in registers, as a column of the separate passes does,
// and reads its neighbours' cells from shared memory; the strip's halo is only along x
// (STEP_HALO lanes each side, computed by both strips that hold them) and its start-up rows.
// The result is the fused pipeline's (fused.glsl) bit for bit.
//
// Iteration t loads row t. The density stage's plane is row t - R (its cells enter at row t);
// the forces stage enters at row t - F (F = 2R once the density of row t - 2R is done this
// iteration, 0 for the "cell" estimator, which reads the mass) and takes plane t - F - R; the
// gather takes the plane that the forces stage finished, t - F - 2R.
#define STREAMED_PASS
#include "include/grid.glsl"
#include "include/layout.glsl"

layout(local_size_x = STREAM_LANES) in;

#if DENSITY_ESTIMATOR_KERNEL
#define FORCES_LAG (2 * STENCIL_RADIUS)
#else
#define FORCES_LAG 0
#endif
#define STATE_ROWS (FORCES_LAG + STENCIL_RADIUS + 1)  // rows t ... t - F - R
#define DENSITY_ROWS (STENCIL_RADIUS + 1)             // rows t - F and t - F - R
#define GATHER_LAG (FORCES_LAG + 2 * STENCIL_RADIUS)

uniform int strip_rows;

shared vec4 ring_motion[STATE_ROWS * STREAM_LANES];  // offset, velocity
shared vec4 ring_matter[STATE_ROWS * STREAM_LANES];  // mass, colour
shared uint ring_solid[STATE_ROWS * STREAM_LANES];
#if DENSITY_ESTIMATOR_KERNEL
shared float ring_density[DENSITY_ROWS * STREAM_LANES];
#endif
shared vec4 moved_motion[STREAM_LANES];  // the row the forces stage finished
shared vec4 moved_matter[STREAM_LANES];

int strip_x;  // the global x of lane 0

int ring_index(ivec2 cell, int rows) {
    // rows below the grid (y down to -STEP_HALO) too: % of a negative number is undefined in GLSL
    return (cell.y + STEP_HALO * rows) % rows * STREAM_LANES + cell.x - strip_x;
}

Cell state_at(ivec2 cell) {
    int i = ring_index(cell, STATE_ROWS);
    return Cell(ring_motion[i].xy, ring_motion[i].zw, ring_matter[i].x, ring_matter[i].yzw);
}

bool solid_at(ivec2 cell) { return ring_solid[ring_index(cell, STATE_ROWS)] != 0u; }

float density_at(ivec2 cell) {
#if DENSITY_ESTIMATOR_KERNEL
    return ring_density[ring_index(cell, DENSITY_ROWS)];
#else
    return state_at(cell).mass;
#endif
}

Cell moved_at(ivec2 cell) {
    int i = cell.x - strip_x;
    return Cell(moved_motion[i].xy, moved_motion[i].zw, moved_matter[i].x, moved_matter[i].yzw);
}

#include "include/step.glsl"

void density_done(ivec2 cell, float rho) {
#if DENSITY_ESTIMATOR_KERNEL
    ring_density[ring_index(cell, DENSITY_ROWS)] = rho;
#endif
}

void moved_done(ivec2 cell, Cell moved) {
    int i = cell.x - strip_x;
    moved_motion[i] = vec4(moved.offset, moved.velocity);
    moved_matter[i] = vec4(moved.mass, moved.colour);
}

void gathered_done(ivec2 cell, Cell c) {
    if (in_domain(cell)) store_cell(cell, c);
}

#include "include/column.glsl"

// Whether lane l computes a stage whose results its neighbours `margin` lanes in read.
bool lane_within(int lane, int margin) { return lane >= margin && lane < STREAM_LANES - margin; }

void main() {
    int lane = int(gl_LocalInvocationID.x);
    strip_x = int(gl_WorkGroupID.x) * (STREAM_LANES - 2 * STEP_HALO) - STEP_HALO;
    int x = strip_x + lane;
    int y0 = int(gl_WorkGroupID.y) * strip_rows;
    // each stage's column: the rows whose results the next stage reads
    ivec2 gather_first = ivec2(x, y0), forces_first = ivec2(x, y0 - STENCIL_RADIUS);
    int forces_cells = strip_rows + 2 * STENCIL_RADIUS;
#if DENSITY_ESTIMATOR_KERNEL
    ivec2 density_first = ivec2(x, y0 - 2 * STENCIL_RADIUS);
    int density_cells = strip_rows + 4 * STENCIL_RADIUS;
    density_start();
#endif
    forces_start();
    gather_start();
    int last_row = y0 + strip_rows - 1 + STEP_HALO;  // the last row any stage reads
    for (int t = y0 - STEP_HALO; t <= last_row + GATHER_LAG - STEP_HALO + STENCIL_RADIUS; t++) {
        if (t <= last_row) {
            ivec2 cell = ivec2(x, t);
            int i = ring_index(cell, STATE_ROWS);
            Cell c = in_domain(cell) ? load_cell(cell) : EMPTY_CELL;
            ring_motion[i] = vec4(c.offset, c.velocity);
            ring_matter[i] = vec4(c.mass, c.colour);
            ring_solid[i] = is_solid(cell) ? 1u : 0u;
        }
        barrier();
        int p;
#if DENSITY_ESTIMATOR_KERNEL
        p = t - STENCIL_RADIUS - density_first.y;
        if (lane_within(lane, STEP_HALO - 2 * STENCIL_RADIUS) && p >= -STENCIL_RADIUS && p < density_cells + STENCIL_RADIUS)
            density_plane(density_first, p, density_cells);
        barrier();
#endif
        p = t - FORCES_LAG - STENCIL_RADIUS - forces_first.y;
        if (lane_within(lane, STEP_HALO - STENCIL_RADIUS) && p >= -STENCIL_RADIUS && p < forces_cells + STENCIL_RADIUS)
            forces_plane(forces_first, p, forces_cells);
        barrier();
        p = t - GATHER_LAG - gather_first.y;
        if (lane_within(lane, STEP_HALO) && p >= -STENCIL_RADIUS && p < strip_rows + STENCIL_RADIUS)
            gather_plane(gather_first, p);
    }
}
