// Storage layout of the state: the only file that knows how a cell is stored.
// A pass reads the *_in buffers and writes the *_out ones; one that defines
// STATE_IN_PLACE (sources and sinks) changes the *_in buffers where they are.
// Its numpy twin (packing and unpacking on the host) is reflow/sim/storage.py.
// In 2D:
//   fp32:   two vec4 a cell, motion = (offset.xy, velocity.xy), matter = (mass, colour.rgb),
//           obstacles in a buffer of their own (32 + 4 bytes a cell);
//   packed: one uvec4 a cell (16 bytes): offset as snorm16 pairs of +-0.5 and velocity as
//           snorm16 pairs of +-velocity_scale (signed, so that a mirrored cell stores exactly
//           the mirrored words), mass as fp32 (so mass conservation stays exact), colour as
//           10-10-10 unorm with the obstacle flag in bit 30.
// In 3D:
//   fp32:   motion = two vec4 a cell (offset.xyz, 0), (velocity.xyz, 0); matter and obstacles
//           as in 2D (48 + 4 bytes a cell);
//   packed: motion = three uints (offset.xy, offset.z | velocity.x, velocity.yz as 16-bit
//           pairs), matter = one uvec2 (mass as fp32; colour and obstacle flag as in 2D): 20 bytes.

struct Cell {
    vecD offset;    // position relative to the cell centre, in [-0.5, 0.5]
    vecD velocity;  // cells per unit time
    float mass;
    vec3 colour;    // mass-weighted RGB
};

const Cell EMPTY_CELL = Cell(vecD(0.0), vecD(0.0), 0.0, vec3(0.0));

#if STORAGE_TEXTURES
// The thesis's pipeline (a benchmark variant): the state in two RGBA32F textures, read
// with texelFetch, written as the fragment's two colour outputs.
uniform sampler2D motion_texture;
uniform sampler2D matter_texture;
layout(location = 0) out vec4 motion_fragment;  // the density pass writes its R32F target here
layout(location = 1) out vec4 matter_fragment;
layout(std430, binding = 4) restrict readonly buffer Solid { uint solid[]; };

bool is_solid(ivec2 cell) {
    return !in_domain(cell) || solid[cell_index(cell)] != 0u;
}

float load_mass(ivec2 cell) {
    return in_domain(cell) ? texelFetch(matter_texture, cell, 0).x : 0.0;
}

Cell load_cell(ivec2 cell) {
    vec4 motion = texelFetch(motion_texture, cell, 0);
    vec4 matter = texelFetch(matter_texture, cell, 0);
    return Cell(motion.xy, motion.zw, matter.x, matter.yzw);
}

void store_cell(ivec2 cell, Cell c) {
    motion_fragment = vec4(c.offset, c.velocity);
    matter_fragment = vec4(c.mass, c.colour);
}

void store_moved(ivec2 cell, Cell moved) { motion_fragment = vec4(moved.offset, moved.velocity); }

#elif STORAGE_PACKED
const uint SOLID_FLAG = 1u << 30;

uniform float velocity_scale;  // stencil_radius / dt: no clamped velocity component is larger

uint pack_colour(vec3 c) {
    uvec3 q = uvec3(round(clamp(c, 0.0, 1.0) * 1023.0));
    return q.r | (q.g << 10) | (q.b << 20);
}

vec3 unpack_colour(uint w) {
    return vec3(uvec3(w, w >> 10, w >> 20) & 1023u) / 1023.0;
}

#if DIMENSIONS == 3
// Motion as three uints a voxel, not a uvec4, so that 512^3 voxels of it (1.5 GiB) fit one
// storage block (NVIDIA's largest is just under 2 GiB).
#ifdef STATE_IN_PLACE
layout(std430, binding = 0) restrict buffer MotionIn { uint motion_in[]; };
layout(std430, binding = 1) restrict buffer MatterIn { uvec2 matter_in[]; };
#define motion_out motion_in
#define matter_out matter_in
#else
layout(std430, binding = 0) restrict readonly buffer MotionIn { uint motion_in[]; };
layout(std430, binding = 1) restrict readonly buffer MatterIn { uvec2 matter_in[]; };
layout(std430, binding = 2) restrict writeonly buffer MotionOut { uint motion_out[]; };
layout(std430, binding = 3) restrict writeonly buffer MatterOut { uvec2 matter_out[]; };
#endif

bool is_solid(ivec3 cell) {
    return !in_domain(cell) || (matter_in[cell_index(cell)].y & SOLID_FLAG) != 0u;
}

float load_mass(ivec3 cell) {
    return in_domain(cell) ? uintBitsToFloat(matter_in[cell_index(cell)].x) : 0.0;
}

Cell load_cell(ivec3 cell) {
    uint i = cell_index(cell);
    uvec3 q = uvec3(motion_in[3u * i], motion_in[3u * i + 1u], motion_in[3u * i + 2u]);
    uvec2 matter = matter_in[i];
    vec2 offset_xy = 0.5 * unpackSnorm2x16(q.x);
    float offset_z = 0.5 * unpackSnorm2x16(q.y).x;
    vec3 velocity = vec3(unpackSnorm2x16(q.y).y, unpackSnorm2x16(q.z)) * velocity_scale;
    return Cell(vec3(offset_xy, offset_z), velocity, uintBitsToFloat(matter.x), unpack_colour(matter.y));
}

// The forces stage's result: only the motion changes.
void store_moved(ivec3 cell, Cell moved) {
    vec3 v = moved.velocity / velocity_scale;
    uint i = 3u * cell_index(cell);
    motion_out[i] = packSnorm2x16(2.0 * moved.offset.xy);
    motion_out[i + 1u] = (packSnorm2x16(vec2(2.0 * moved.offset.z, 0.0)) & 0xFFFFu)
                         | (packSnorm2x16(vec2(0.0, v.x)) & 0xFFFF0000u);
    motion_out[i + 2u] = packSnorm2x16(v.yz);
}

void store_cell(ivec3 cell, Cell c) {
    store_moved(cell, c);
    uint i = cell_index(cell);
    matter_out[i] = uvec2(floatBitsToUint(c.mass), pack_colour(c.colour) | (matter_in[i].y & SOLID_FLAG));
}
#else
#ifdef STATE_IN_PLACE
layout(std430, binding = 0) restrict buffer StateIn { uvec4 state_in[]; };
#define state_out state_in
#else
layout(std430, binding = 0) restrict readonly buffer StateIn { uvec4 state_in[]; };
layout(std430, binding = 2) restrict writeonly buffer StateOut { uvec4 state_out[]; };
#endif

bool is_solid(ivec2 cell) {
    return !in_domain(cell) || (state_in[cell_index(cell)].w & SOLID_FLAG) != 0u;
}

float load_mass(ivec2 cell) {
    return in_domain(cell) ? uintBitsToFloat(state_in[cell_index(cell)].z) : 0.0;
}

uvec4 pack_cell(Cell c) {
    return uvec4(packSnorm2x16(2.0 * c.offset), packSnorm2x16(c.velocity / velocity_scale), floatBitsToUint(c.mass),
                 pack_colour(c.colour));
}

Cell unpack_cell(uvec4 q) {
    return Cell(0.5 * unpackSnorm2x16(q.x), unpackSnorm2x16(q.y) * velocity_scale, uintBitsToFloat(q.z),
                unpack_colour(q.w));
}

Cell load_cell(ivec2 cell) { return unpack_cell(state_in[cell_index(cell)]); }

void store_cell(ivec2 cell, Cell c) {
    uint i = cell_index(cell);
    state_out[i] = pack_cell(c) | uvec4(0u, 0u, 0u, state_in[i].w & SOLID_FLAG);
}

// The cell as storing and loading it again gives it back, for state kept in shared memory
// between steps (shaders/fused.glsl), so that two steps of a dispatch are two stored steps.
Cell as_stored(Cell c) { return unpack_cell(pack_cell(c)); }

// The forces stage's result: the whole cell with its new velocity.
void store_moved(ivec2 cell, Cell moved) { store_cell(cell, moved); }
#endif

#else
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

// Outside the domain counts as solid: the border is a wall.
bool is_solid(ivecD cell) {
    return !in_domain(cell) || solid[cell_index(cell)] != 0u;
}

float load_mass(ivecD cell) {
    return in_domain(cell) ? matter_in[cell_index(cell)].x : 0.0;
}

Cell load_cell(ivecD cell) {
    uint i = cell_index(cell);
    vec4 matter = matter_in[i];
#if DIMENSIONS == 3
    return Cell(motion_in[2u * i].xyz, motion_in[2u * i + 1u].xyz, matter.x, matter.yzw);
#else
    return Cell(motion_in[i].xy, motion_in[i].zw, matter.x, matter.yzw);
#endif
}

// The forces stage's result: only the motion changes.
void store_moved(ivecD cell, Cell moved) {
    uint i = cell_index(cell);
#if DIMENSIONS == 3
    motion_out[2u * i] = vec4(moved.offset, 0.0);
    motion_out[2u * i + 1u] = vec4(moved.velocity, 0.0);
#else
    motion_out[i] = vec4(moved.offset, moved.velocity);
#endif
}

void store_cell(ivecD cell, Cell c) {
    store_moved(cell, c);
    matter_out[cell_index(cell)] = vec4(c.mass, c.colour);
}

Cell as_stored(Cell c) { return c; }
#endif

#if STORAGE_TEXTURES
uniform sampler2D density_texture;
#define density_at_index(cell) texelFetch(density_texture, cell, 0).x
#define store_density(cell, rho) (motion_fragment = vec4(rho))
#else
// SPH density of every cell with mass (the "kernel" estimator's own pass).
layout(std430, binding = 5) restrict buffer Density { float density[]; };
#define density_at_index(cell) density[cell_index(cell)]
#endif
#if FORCE_FIELD
// A user's acceleration field, added to gravity: one vecD a cell (a vec4 in 3D: std430 pads vec3s).
#if DIMENSIONS == 3
layout(std430, binding = 8) restrict readonly buffer ForceField { vec4 force_field[]; };
#else
layout(std430, binding = 8) restrict readonly buffer ForceField { vec2 force_field[]; };
#endif
#endif

float load_density(ivecD cell) {
#if DENSITY_ESTIMATOR_KERNEL
    return in_domain(cell) ? density_at_index(cell) : 0.0;
#else
    return load_mass(cell);
#endif
}

#if !STORAGE_TEXTURES
void store_density(ivecD cell, float rho) {
    density[cell_index(cell)] = rho;
}
#endif

vecD load_force(ivecD cell) {
#if FORCE_FIELD
#if DIMENSIONS == 3
    return force_field[cell_index(cell)].xyz;
#else
    return force_field[cell_index(cell)];
#endif
#else
    return vecD(0.0);
#endif
}
