// Sources and sinks: one dispatch per emitter over the tiles of its bounding box.
// Each work-group owns one ledger slot and adds to it, in double precision, exactly
// the mass its cells gained or lost, so injected and removed mass are known to rounding.
#define STATE_IN_PLACE
#include "include/grid.glsl"
#include "include/layout.glsl"

const int SOURCE_RATE = 0, SOURCE_FILL = 1, SINK_RATE = 2, SINK_DRAIN = 3;
const int SHAPE_CIRCLE = 0, SHAPE_RECTANGLE = 1;

struct Emitter {
    vec4 shape;     // centre.xy, extent.xy (radius twice, or half-sizes)
    vec4 motion;    // velocity.xy, amount (mass per cell per step, or density), kind
    vec4 colour;    // rgb, shape kind
    ivec4 tiles;    // first cell of the bounding box .xy, tiles per row, first ledger slot
};

layout(std430, binding = 6) restrict readonly buffer Emitters { Emitter emitters[]; };
layout(std430, binding = 7) restrict buffer Ledger { double ledger[]; };

uniform int emitter_index;

shared double group_change[gl_WorkGroupSize.x * gl_WorkGroupSize.y];

bool covers(Emitter e, ivec2 cell) {
    vec2 rel = vec2(cell) + 0.5 - e.shape.xy;
    if (int(e.colour.w) == SHAPE_CIRCLE) return dot(rel, rel) <= e.shape.z * e.shape.z;
    return all(lessThanEqual(abs(rel), e.shape.zw));
}

// Applies the emitter to one cell; returns the change of its mass.
double emit(Emitter e, ivec2 cell) {
    Cell c = load_cell(cell);
    float before = c.mass;
    int kind = int(e.motion.w);
    float amount = e.motion.z;
    if (kind == SOURCE_RATE || kind == SOURCE_FILL) {
        float added = kind == SOURCE_RATE ? amount : max(amount - c.mass, 0.0);
        float after = c.mass + added;
        if (after > 0.0) {
            c.colour = (c.mass * c.colour + added * e.colour.rgb) / after;
            c.offset = c.mass * c.offset / after;
        }
        c.mass = after;
        c.velocity = e.motion.xy;
    } else if (kind == SINK_RATE) {
        c.mass = max(c.mass - amount, 0.0);
    } else {
        c.mass = 0.0;
    }
    if (c.mass <= 0.0) c = Cell(vec2(0.0), vec2(0.0), 0.0, vec3(0.0));
    store_cell(cell, c);
    return double(c.mass) - double(before);
}

void main() {
    Emitter e = emitters[emitter_index];
    uint tile = gl_WorkGroupID.x;
    ivec2 tile_origin = e.tiles.xy + ivec2(int(tile) % e.tiles.z, int(tile) / e.tiles.z) * ivec2(gl_WorkGroupSize.xy);
    ivec2 cell = tile_origin + ivec2(gl_LocalInvocationID.xy);
    double change = 0.0;
    if (in_domain(cell) && !is_solid(cell) && covers(e, cell)) change = emit(e, cell);

    uint lane = gl_LocalInvocationIndex;
    group_change[lane] = change;
    barrier();
    for (uint stride = gl_WorkGroupSize.x * gl_WorkGroupSize.y / 2u; stride > 0u; stride /= 2u) {
        if (lane < stride) group_change[lane] += group_change[lane + stride];
        barrier();
    }
    if (lane == 0u) ledger[e.tiles.w + int(tile)] += group_change[0];
}
