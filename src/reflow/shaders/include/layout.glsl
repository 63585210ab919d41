// Storage layout of the state: the only file that knows how a cell is stored.
// fp32, two vec4 a cell: motion = (offset.xy, velocity.xy), matter = (mass, colour.rgb).
// A pass reads the *_in buffers and writes the *_out ones; one that defines
// STATE_IN_PLACE (sources and sinks) changes the *_in buffers where they are.

struct Cell {
    vec2 offset;    // position relative to the cell centre, in [-0.5, 0.5]
    vec2 velocity;  // cells per unit time
    float mass;
    vec3 colour;    // mass-weighted RGB
};

#ifdef STATE_IN_PLACE
layout(std430, binding = 0) restrict buffer MotionIn { vec4 motion_in[]; };
layout(std430, binding = 1) restrict buffer MatterIn { vec4 matter_in[]; };
#define motion_out motion_in
#define matter_out matter_in
#else
layout(std430, binding = 0) restrict readonly buffer MotionIn { vec4 motion_in[]; };
layout(std430, binding = 1) restrict readonly buffer MatterIn { vec4 matter_in[]; };
layout(std430, binding = 2) restrict writeonly buffer MotionOut { vec4 motion_out[]; };
layout(std430, binding = 3) restrict writeonly buffer MatterOut { vec4 matter_out[]; };
#endif
layout(std430, binding = 4) restrict readonly buffer Solid { uint solid[]; };
// SPH density of every cell with mass (the "kernel" estimator's own pass).
layout(std430, binding = 5) restrict buffer Density { float density[]; };
#if FORCE_FIELD
// A user's acceleration field, one vec2 a cell, added to gravity.
layout(std430, binding = 8) restrict readonly buffer ForceField { vec2 force_field[]; };
#endif

// Outside the domain counts as solid: the border is a wall.
bool is_solid(ivec2 cell) {
    return !in_domain(cell) || solid[cell_index(cell)] != 0u;
}

float load_mass(ivec2 cell) {
    return in_domain(cell) ? matter_in[cell_index(cell)].x : 0.0;
}

Cell load_cell(ivec2 cell) {
    vec4 motion = motion_in[cell_index(cell)];
    vec4 matter = matter_in[cell_index(cell)];
    return Cell(motion.xy, motion.zw, matter.x, matter.yzw);
}

void store_motion(ivec2 cell, vec2 offset, vec2 velocity) {
    motion_out[cell_index(cell)] = vec4(offset, velocity);
}

void store_cell(ivec2 cell, Cell c) {
    motion_out[cell_index(cell)] = vec4(c.offset, c.velocity);
    matter_out[cell_index(cell)] = vec4(c.mass, c.colour);
}

float load_density(ivec2 cell) {
#if DENSITY_ESTIMATOR_KERNEL
    return in_domain(cell) ? density[cell_index(cell)] : 0.0;
#else
    return load_mass(cell);
#endif
}

void store_density(ivec2 cell, float rho) {
    density[cell_index(cell)] = rho;
}

vec2 load_force(ivec2 cell) {
#if FORCE_FIELD
    return force_field[cell_index(cell)];
#else
    return vec2(0.0);
#endif
}
