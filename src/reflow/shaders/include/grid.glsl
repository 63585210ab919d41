// The grid: cell indexing, the domain, obstacles and the stencil, in DIMENSIONS = 2 or 3.
// vecD and ivecD are the vectors of the grid's dimension, so that the physics is written
// once for both. STENCIL_RADIUS (R) is a compile-time constant so that stencil loops unroll.

// NVIDIA's compiler keeps the stencil loops as loops, with an integer division for every offset,
// unless asked to unroll them (1.03x the default step's speed at 8192^2 on an H100, 1.09x packed;
// BENCHMARKS.md); other compilers ignore the pragma.
#pragma optionNV(unroll all)

#define STENCIL_WIDTH (2 * STENCIL_RADIUS + 1)
#define LAST_AXIS (DIMENSIONS - 1)
// The cells an invocation of the separate passes takes, along the last axis (column.glsl).
#ifndef COLUMN
#define COLUMN 1
#endif
#if DIMENSIONS == 3
#define vecD vec3
#define ivecD ivec3
#define STENCIL_CELLS (STENCIL_WIDTH * STENCIL_WIDTH * STENCIL_WIDTH)
uniform ivec3 grid_size;
#else
#define vecD vec2
#define ivecD ivec2
#define STENCIL_CELLS (STENCIL_WIDTH * STENCIL_WIDTH)
uniform ivec2 grid_size;
#endif

bool in_domain(ivecD cell) {
    return all(greaterThanEqual(cell, ivecD(0))) && all(lessThan(cell, grid_size));
}

// Cells are stored x fastest, then y, then z.
uint cell_index(ivecD cell) {
#if DIMENSIONS == 3
    return (uint(cell.z) * uint(grid_size.y) + uint(cell.y)) * uint(grid_size.x) + uint(cell.x);
#else
    return uint(cell.y) * uint(grid_size.x) + uint(cell.x);
#endif
}

uint cell_count() {
#if DIMENSIONS == 3
    return uint(grid_size.x) * uint(grid_size.y) * uint(grid_size.z);
#else
    return uint(grid_size.x) * uint(grid_size.y);
#endif
}

ivecD cell_at_index(uint i) {
    uint w = uint(grid_size.x), h = uint(grid_size.y);
#if DIMENSIONS == 3
    return ivec3(i % w, (i / w) % h, i / (w * h));
#else
    return ivec2(i % w, i / w);
#endif
}

// Offset k of the stencil, x fastest: the order in which every stencil loop visits them.
ivecD stencil_offset(int k) {
    ivecD d;
    d.x = k % STENCIL_WIDTH - STENCIL_RADIUS;
    d.y = (k / STENCIL_WIDTH) % STENCIL_WIDTH - STENCIL_RADIUS;
#if DIMENSIONS == 3
    d.z = k / (STENCIL_WIDTH * STENCIL_WIDTH) - STENCIL_RADIUS;
#endif
    return d;
}

const int STENCIL_CENTRE = STENCIL_CELLS / 2;  // the offset 0

// The stencil's rows along x: W of them in 2D, W*W in 3D; row j's middle offset (0, dy[, dz]) is
// k = j * W + R, and k + dx and k - dx are mirror images. The loops that sum over the stencil
// visit it row by row, the middle first and then each pair (k + dx, k - dx) added together: a
// set-up symmetric under x -> -x then sums the same numbers in the same order on both sides
// and stays symmetric bit for bit. The sums are `precise`, so that no compiler reorders or
// fuses their additions (NVIDIA's did, differently on the two sides).
const int STENCIL_ROWS = STENCIL_CELLS / STENCIL_WIDTH;

int row_middle(int row) { return row * STENCIL_WIDTH + STENCIL_RADIUS; }

// A set of stencil offsets (e.g. the solid neighbours), one bit an offset.
#if STENCIL_CELLS <= 32
#define StencilMask uint
#define EMPTY_MASK 0u
bool mask_has(uint mask, int k) { return (mask & (1u << uint(k))) != 0u; }
uint mask_with(uint mask, int k) { return mask | (1u << uint(k)); }
#else
#define StencilMask uvec4
#define EMPTY_MASK uvec4(0u)
bool mask_has(uvec4 mask, int k) { return (mask[k >> 5] & (1u << uint(k & 31))) != 0u; }
uvec4 mask_with(uvec4 mask, int k) {
    mask[k >> 5] |= 1u << uint(k & 31);
    return mask;
}
#endif

#if FRAGMENT_PASS
// A pass of the thesis's pipeline (bench/fragment.py): a full-screen draw, one fragment a cell.
ivec2 this_column() { return ivec2(gl_FragCoord.xy); }
#elif !defined(FRAGMENT_STAGE) && !defined(PICTURE_PASS) && !defined(STREAMED_PASS) && !defined(FUSED_PASS)
// The compute passes of the grid, in work-groups of the host's shape (sim/emitters.py WORKGROUP):
// one invocation a column of cells for density, forces and reintegrate (this_column), one a cell
// for emit and reduce. The viewer's fragment shader finds its cell itself, the
// picture passes (render.glsl, raymarch.glsl) run one invocation a pixel, streamed.glsl one a
// column of a strip and fused.glsl one a cell of a square tile.
layout(local_size_x = WORKGROUP_X, local_size_y = WORKGROUP_Y, local_size_z = WORKGROUP_Z) in;

// The first cell of the invocation's column of COLUMN cells along the last axis, or ivecD(-1)
// for the invocations past the grid's edge.
ivecD this_column() {
#if DIMENSIONS == 3
    ivec3 cell = ivec3(gl_GlobalInvocationID);
#else
    ivec2 cell = ivec2(gl_GlobalInvocationID.xy);
#endif
    cell[LAST_AXIS] *= COLUMN;
    return in_domain(cell) ? cell : ivecD(-1);
}
#endif
