// Forces pass (the thesis's "simulation"): SPH pressure and viscosity over the
// stencil, gravity and the force field, then the speed clamp and the walls.
// Writes the new velocity.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/sph.glsl"
#include "include/walls.glsl"

uniform float dt;
uniform float kernel_radius;
uniform float viscosity;
uniform vec2 gravity;
uniform vec4 brush;           // centre.xy, radius, strength (0: no brush)
uniform vec2 brush_velocity;

void main() {
    ivec2 cell = this_cell();
    if (cell.x < 0) return;
    Cell me = load_cell(cell);
    if (me.mass <= 0.0) {
        store_motion(cell, me.offset, vec2(0.0));
        return;
    }
    float h = kernel_radius;
    float floor_rho = DENSITY_FLOOR * rest_density;
    float rho = load_density(cell);
    float rho_i = max(rho, floor_rho);
    float p_i = equation_of_state(rho);
    vec2 accel = gravity + load_force(cell)
               + brush_force(vec2(cell) + 0.5 + me.offset, me.velocity, brush, brush_velocity);
    uint solid_bits = 0u;
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        ivec2 d = ivec2(dx, dy);
        ivec2 other = cell + d;
        if (is_solid(other)) { solid_bits |= stencil_bit(d); continue; }
        if (dx == 0 && dy == 0) continue;
        Cell them = load_cell(other);
        vec2 x_ij = me.offset - (vec2(d) + them.offset);
        float dist = length(x_ij);
        if (them.mass <= 0.0 || dist <= MIN_DISTANCE || dist >= h) continue;
        vec2 grad = kernel_dw(dist, h) / dist * x_ij;
        float rho_raw = load_density(other);
        float rho_j = max(rho_raw, floor_rho);
        accel += pressure_term(p_i, rho_i, equation_of_state(rho_raw), rho_j, them.mass, grad);
        accel += viscosity_term(viscosity, rho_i, rho_j, them.mass, x_ij, grad, me.velocity - them.velocity, h);
    }
    vec2 displacement = clamp_displacement(dt * (me.velocity + dt * accel));
    displacement = confine_to_fluid(me.offset, displacement, solid_bits);
    store_motion(cell, me.offset, displacement / dt);
}
