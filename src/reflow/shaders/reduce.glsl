// Diagnostics: each work-group sums a grid-stride share of the cells, in double
// precision, into one row of partial moments; the host adds the (few) rows.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/slab.glsl"

// The row of MOMENTS (the host's): mass, kinetic energy, momentum x, y, z, the largest speed
// (at MOMENT_MAX_SPEED) and the filled cells (at MOMENT_FILLED).

layout(std430, binding = 6) restrict writeonly buffer Partials { double partials[]; };


const uint THREADS = gl_WorkGroupSize.x * gl_WorkGroupSize.y * gl_WorkGroupSize.z;
shared double group_moments[MOMENTS][THREADS];

void main() {
    uint lane = gl_LocalInvocationIndex;
    uint cells = cell_count();
    double sums[MOMENTS];
    for (int k = 0; k < MOMENTS; k++) sums[k] = 0.0;
    for (uint i = gl_WorkGroupID.x * THREADS + lane; i < cells; i += gl_NumWorkGroups.x * THREADS) {
        ivecD cell = cell_at_index(i);
        if (!is_owned(cell)) continue;  // a halo cell is counted by its owner
        Cell c = load_cell(cell);
        float mass = c.mass;
        double m = double(mass);
        sums[0] += m;
        for (int axis = 0; axis < DIMENSIONS; axis++) {
            double v = double(c.velocity[axis]);
            sums[1] += 0.5 * m * v * v;
            sums[2 + axis] += m * v;
        }
        if (mass > 0.0) sums[MOMENT_MAX_SPEED] = max(sums[MOMENT_MAX_SPEED], double(length(c.velocity)));
        if (mass > 0.0) sums[MOMENT_FILLED] += 1.0;
    }
    for (int k = 0; k < MOMENTS; k++) group_moments[k][lane] = sums[k];
    barrier();
    for (uint stride = THREADS / 2u; stride > 0u; stride /= 2u) {
        if (lane < stride) {
            for (int k = 0; k < MOMENTS; k++) {
                double other = group_moments[k][lane + stride];
                group_moments[k][lane] = k == MOMENT_MAX_SPEED ? max(group_moments[k][lane], other) : group_moments[k][lane] + other;
            }
        }
        barrier();
    }
    if (lane == 0u) {
        for (int k = 0; k < MOMENTS; k++) partials[gl_WorkGroupID.x * MOMENTS + k] = group_moments[k][0];
    }
}
