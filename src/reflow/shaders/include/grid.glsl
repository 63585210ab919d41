// The grid: cell indexing, the domain, obstacles and the stencil.
// STENCIL_RADIUS (R) is a compile-time constant so that every stencil loop unrolls.

#define STENCIL_WIDTH (2 * STENCIL_RADIUS + 1)

uniform ivec2 grid_size;

bool in_domain(ivec2 cell) {
    return all(greaterThanEqual(cell, ivec2(0))) && all(lessThan(cell, grid_size));
}

uint cell_index(ivec2 cell) {
    return uint(cell.y) * uint(grid_size.x) + uint(cell.x);
}

// Bit of stencil offset d in a mask of the (2R+1)^2 neighbourhood.
uint stencil_bit(ivec2 d) {
    return 1u << uint((d.y + STENCIL_RADIUS) * STENCIL_WIDTH + (d.x + STENCIL_RADIUS));
}

#if FRAGMENT_PASS
// A pass of the thesis's pipeline (bench/fragment.py): a full-screen draw, one fragment a cell.
ivec2 this_cell() { return ivec2(gl_FragCoord.xy); }
#elif !defined(FRAGMENT_STAGE)  // the compute passes; the viewer's fragment shader finds its cell itself
layout(local_size_x = 16, local_size_y = 16) in;

// The invocation's cell, or ivec2(-1) for the invocations past the grid's edge.
ivec2 this_cell() {
    ivec2 cell = ivec2(gl_GlobalInvocationID.xy);
    return in_domain(cell) ? cell : ivec2(-1);
}
#endif
