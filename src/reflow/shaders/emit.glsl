// Sources and sinks: one dispatch per emitter over the tiles of its bounding box.
// Each work-group owns one ledger slot and adds to it, in double precision, exactly
// the mass its cells gained or lost, so injected and removed mass are known to rounding.
#define STATE_IN_PLACE
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/slab.glsl"

// The emitter kinds (SOURCE_RATE, SOURCE_FILL, PAINT_FILL, SINK_RATE, else a drain) and SHAPE_CIRCLE (else a
// rectangle or box) are the host's (reflow/sim/reference.py, emitters.py).

// One row of the table built by reflow/sim/emitters.py (z components unused in 2D).
struct Emitter {
    vec4 centre;    // xyz, shape kind
    vec4 extent;    // the radius in every component, or the half-sizes; amount (mass per cell per step, or density)
    vec4 motion;    // velocity xyz, kind
    vec4 colour;    // rgb
    ivec4 tiles;    // first cell of the bounding box xyz, first ledger slot
    ivec4 across;   // tiles of the bounding box along x and y
};

layout(std430, binding = 6) restrict readonly buffer Emitters { Emitter emitters[]; };
layout(std430, binding = 7) restrict buffer Ledger { double ledger[]; };

uniform int emitter_index;

const uint GROUP_SIZE = gl_WorkGroupSize.x * gl_WorkGroupSize.y * gl_WorkGroupSize.z;
shared double group_change[GROUP_SIZE];

bool covers(Emitter e, ivecD cell) {
    vecD rel = vecD(whole_grid_cell(cell)) + 0.5 - vecD(e.centre);  // the table is in whole-grid coordinates
    if (int(e.centre.w) == SHAPE_CIRCLE) {
        // summed in order, each product rounded, as Emitter.covers does: the host counts the same
        // cells when it divides a rate between them (dot() may fuse and round differently)
        precise float squared = rel.x * rel.x + rel.y * rel.y;
#if DIMENSIONS == 3
        squared = squared + rel.z * rel.z;
#endif
        return squared <= e.extent.x * e.extent.x;
    }
    return all(lessThanEqual(abs(rel), vecD(e.extent)));
}

// The cell ``c`` once the emitter has acted on it (reflow/sim/reference.py emit).
Cell emit(Emitter e, Cell c) {
    int kind = int(e.motion.w);
    float amount = e.extent.w;
    if (kind == SOURCE_RATE || kind == SOURCE_FILL || kind == PAINT_FILL) {
        float added = kind == SOURCE_RATE ? amount : max(amount - c.mass, 0.0);
        float after = c.mass + added;
        if (after > 0.0) {
            c.colour = (c.mass * c.colour + added * e.colour.rgb) / after;
            c.offset = c.mass * c.offset / after;
        }
        if (kind != PAINT_FILL) {
            c.velocity = vecD(e.motion);  // a source sets its cells' motion: a nozzle
        } else if (added > 0.0) {
            c.velocity = (c.mass * c.velocity + added * vecD(e.motion)) / after;  // paint joins the fluid's
        }
        c.mass = after;
    } else if (kind == SINK_RATE) {
        c.mass = max(c.mass - amount, 0.0);
    } else {
        c.mass = 0.0;
    }
    if (c.mass <= 0.0) c = EMPTY_CELL;
    return c;
}

void main() {
    Emitter e = emitters[emitter_index];
    // the tiles are numbered in rows of gl_NumWorkGroups.x (gpu/shaders.py linear_groups)
    uint tile = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
    uvec3 across = uvec3(e.across.xyz);
    if (tile >= across.x * across.y * across.z) return;  // the last row's spare groups
    uvec3 tile_cell = uvec3(tile % across.x, (tile / across.x) % across.y, tile / (across.x * across.y));
    // In unsigned arithmetic: NVIDIA's compiler (580) crashes on ivec3(gl_WorkGroupSize) in this product.
    ivecD cell = ivecD(e.tiles) + ivecD(ivec3(tile_cell * gl_WorkGroupSize + gl_LocalInvocationID));
    double change = 0.0;
    if (in_domain(cell) && !is_solid(cell) && covers(e, cell)) {
        Cell before = load_cell(cell);
        Cell after = emit(e, before);
        store_cell(cell, after);
        change = double(after.mass) - double(before.mass);
    }

    uint lane = gl_LocalInvocationIndex;
    group_change[lane] = is_owned(cell) ? change : 0.0;  // a halo cell's change is its owner's to count
    barrier();
    for (uint stride = GROUP_SIZE / 2u; stride > 0u; stride /= 2u) {
        if (lane < stride) group_change[lane] += group_change[lane + stride];
        barrier();
    }
    if (lane == 0u) ledger[uint(e.tiles.w) + tile] += group_change[0];
}
