// The stages of a step for one cell, written against four accessors that the pass
// including this file defines first, so that the separate passes (global memory) and
// the fused pass (a shared-memory tile) run the very same physics:
//   Cell state_at(ivec2 cell)     the cell at the start of the step (empty outside the grid)
//   bool solid_at(ivec2 cell)     an obstacle, or outside the grid
//   float density_at(ivec2 cell)  its density (the SPH sum, or its mass for "cell")
//   Cell moved_at(ivec2 cell)     the cell after the forces stage (its new velocity)
#include "include/sph.glsl"
#include "include/walls.glsl"
#include "include/boxes.glsl"

uniform float dt;
uniform float kernel_radius;
uniform float viscosity;
uniform vec2 gravity;
uniform vec4 brush;           // centre.xy, radius, strength (0: no brush)
uniform vec2 brush_velocity;

const Cell EMPTY_CELL = Cell(vec2(0.0), vec2(0.0), 0.0, vec3(0.0));

// rho_i = sum_j m_j W(|x_i - x_j|, h), for a cell with mass.
float sph_density(ivec2 cell, Cell me) {
    float rho = 0.0;
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        ivec2 d = ivec2(dx, dy);
        Cell them = state_at(cell + d);
        vec2 x_ij = me.offset - (vec2(d) + them.offset);
        rho += them.mass * kernel_w(length(x_ij), kernel_radius);
    }
    return rho;
}

// The forces stage ("simulation"): SPH pressure and viscosity, gravity, the force field and
// the brush; then the speed clamp and the walls. The new velocity of a cell with mass.
vec2 forces_velocity(ivec2 cell, Cell me) {
    float h = kernel_radius;
    float floor_rho = DENSITY_FLOOR * rest_density;
    float rho = density_at(cell);
    float rho_i = max(rho, floor_rho);
    float p_i = equation_of_state(rho);
    vec2 accel = gravity + load_force(cell)
               + brush_force(vec2(cell) + 0.5 + me.offset, me.velocity, brush, brush_velocity);
    uint solid_bits = 0u;
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        ivec2 d = ivec2(dx, dy);
        ivec2 other = cell + d;
        if (solid_at(other)) { solid_bits |= stencil_bit(d); continue; }
        if (dx == 0 && dy == 0) continue;
        Cell them = state_at(other);
        vec2 x_ij = me.offset - (vec2(d) + them.offset);
        float dist = length(x_ij);
        if (them.mass <= 0.0 || dist <= MIN_DISTANCE || dist >= h) continue;
        vec2 grad = kernel_dw(dist, h) / dist * x_ij;
        float rho_raw = density_at(other);
        float rho_j = max(rho_raw, floor_rho);
        accel += pressure_term(p_i, rho_i, equation_of_state(rho_raw), rho_j, them.mass, grad);
        accel += viscosity_term(viscosity, rho_i, rho_j, them.mass, x_ij, grad, me.velocity - them.velocity, h);
    }
    vec2 displacement = clamp_displacement(dt * (me.velocity + dt * accel));
    return confine_to_fluid(me.offset, displacement, solid_bits) / dt;
}

// Reintegration: the parts of the neighbours' moved boxes that overlap this cell: mass,
// and mass-weighted position, velocity and colour.
Cell gather(ivec2 cell) {
    float mass = 0.0;
    vec2 weighted_offset = vec2(0.0);
    vec2 weighted_velocity = vec2(0.0);
    vec3 weighted_colour = vec3(0.0);
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        Cell them = moved_at(cell + ivec2(dx, dy));
        if (them.mass <= 0.0) continue;
        vec2 centre = them.offset + dt * them.velocity;
        vec2 x = box_overlap(centre.x, float(-dx), diffusion_radius);
        vec2 y = box_overlap(centre.y, float(-dy), diffusion_radius);
        float share = x[0] * y[0] * them.mass;
        mass += share;
        weighted_offset += share * vec2(x[1], y[1]);
        weighted_velocity += share * them.velocity;
        weighted_colour += share * them.colour;
    }
    if (mass <= 0.0) return EMPTY_CELL;
    return Cell(clamp(weighted_offset / mass, -0.5, 0.5), weighted_velocity / mass, mass, weighted_colour / mass);
}
