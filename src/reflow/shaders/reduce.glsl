// Diagnostics: each work-group sums a grid-stride share of the cells, in double
// precision, into one row of partial moments; the host adds the (few) rows.
#include "include/grid.glsl"
#include "include/layout.glsl"

const int MOMENTS = 6;  // mass, kinetic energy, momentum x, momentum y, max speed, filled cells

layout(std430, binding = 6) restrict writeonly buffer Partials { double partials[]; };

uniform float filled_threshold;

shared double group_moments[MOMENTS][gl_WorkGroupSize.x * gl_WorkGroupSize.y];

void main() {
    uint lane = gl_LocalInvocationIndex;
    uint threads = gl_WorkGroupSize.x * gl_WorkGroupSize.y;
    uint cells = uint(grid_size.x) * uint(grid_size.y);
    double sums[MOMENTS] = double[MOMENTS](0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (uint i = gl_WorkGroupID.x * threads + lane; i < cells; i += gl_NumWorkGroups.x * threads) {
        Cell c = load_cell(ivec2(i % uint(grid_size.x), i / uint(grid_size.x)));
        float mass = c.mass;
        double m = double(mass);
        double vx = double(c.velocity.x), vy = double(c.velocity.y);
        sums[0] += m;
        sums[1] += 0.5 * m * (vx * vx + vy * vy);
        sums[2] += m * vx;
        sums[3] += m * vy;
        if (mass > 0.0) sums[4] = max(sums[4], double(length(c.velocity)));
        if (mass > filled_threshold) sums[5] += 1.0;
    }
    for (int k = 0; k < MOMENTS; k++) group_moments[k][lane] = sums[k];
    barrier();
    for (uint stride = threads / 2u; stride > 0u; stride /= 2u) {
        if (lane < stride) {
            for (int k = 0; k < MOMENTS; k++) {
                double other = group_moments[k][lane + stride];
                group_moments[k][lane] = k == 4 ? max(group_moments[k][lane], other) : group_moments[k][lane] + other;
            }
        }
        barrier();
    }
    if (lane == 0u) {
        for (int k = 0; k < MOMENTS; k++) partials[gl_WorkGroupID.x * MOMENTS + k] = group_moments[k][0];
    }
}
