// Reintegration pass: every cell gathers the parts of its neighbours' moved boxes
// that overlap it: mass, and mass-weighted position, velocity and colour.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/boxes.glsl"

uniform float dt;
uniform float diffusion_radius;

void main() {
    ivec2 cell = this_cell();
    if (cell.x < 0) return;
    float mass = 0.0;
    vec2 weighted_offset = vec2(0.0);
    vec2 weighted_velocity = vec2(0.0);
    vec3 weighted_colour = vec3(0.0);
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        ivec2 d = ivec2(dx, dy);
        ivec2 source = cell + d;
        if (!in_domain(source)) continue;
        Cell them = load_cell(source);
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
    Cell result = Cell(vec2(0.0), vec2(0.0), 0.0, vec3(0.0));
    if (mass > 0.0) {
        result = Cell(clamp(weighted_offset / mass, -0.5, 0.5), weighted_velocity / mass, mass, weighted_colour / mass);
    }
    store_cell(cell, result);
}
