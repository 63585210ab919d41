// The stages of a step for one cell, written against four accessors that the pass
// including this file defines first, so that the separate passes (global memory) and
// the fused pass (a shared-memory tile) run the very same physics:
//   Cell state_at(ivecD cell)     the cell at the start of the step (empty outside the grid)
//   bool solid_at(ivecD cell)     an obstacle, or outside the grid
//   float density_at(ivecD cell)  its density (the SPH sum, or its mass for "cell")
//   Cell moved_at(ivecD cell)     the cell after the forces stage (its new velocity)
#include "include/sph.glsl"
#include "include/walls.glsl"
#include "include/boxes.glsl"

uniform float dt;
uniform float kernel_radius;
uniform float viscosity;
uniform vecD gravity;
uniform vecD brush_centre;
uniform vec2 brush_shape;  // radius, strength (0: no brush)
uniform vecD brush_velocity;

const Cell EMPTY_CELL = Cell(vecD(0.0), vecD(0.0), 0.0, vec3(0.0));

// One neighbour's term of the density sum.
float density_term(ivecD cell, Cell me, int k) {
    ivecD d = stencil_offset(k);
    Cell them = state_at(cell + d);
    vecD x_ij = me.offset - (vecD(d) + them.offset);
    return them.mass * kernel_w(length(x_ij), kernel_radius);
}

// rho_i = sum_j m_j W(|x_i - x_j|, h), for a cell with mass, in mirror pairs (grid.glsl).
float sph_density(ivecD cell, Cell me) {
    precise float rho = 0.0;
    for (int row = 0; row < STENCIL_ROWS; row++) {
        int k = row_middle(row);
        rho += density_term(cell, me, k);
        rho += density_term(cell, me, k + 1) + density_term(cell, me, k - 1);
#if STENCIL_RADIUS == 2
        rho += density_term(cell, me, k + 2) + density_term(cell, me, k - 2);
#endif
    }
    return rho;
}

// One neighbour's pressure and viscous acceleration on a cell with mass (zero for a solid,
// empty or coincident neighbour); records a solid neighbour in solid_cells.
vecD neighbour_acceleration(ivecD cell, Cell me, int k, float p_i, float rho_i, inout StencilMask solid_cells) {
    ivecD d = stencil_offset(k);
    ivecD other = cell + d;
    if (solid_at(other)) {
        solid_cells = mask_with(solid_cells, k);
        return vecD(0.0);
    }
    if (k == STENCIL_CENTRE) return vecD(0.0);
    float h = kernel_radius;
    Cell them = state_at(other);
    vecD x_ij = me.offset - (vecD(d) + them.offset);
    float dist = length(x_ij);
    if (them.mass <= 0.0 || dist <= MIN_DISTANCE || dist >= h) return vecD(0.0);
    vecD grad = kernel_dw(dist, h) / dist * x_ij;
    float rho_raw = density_at(other);
    float rho_j = max(rho_raw, DENSITY_FLOOR * rest_density);
    return pressure_term(p_i, rho_i, equation_of_state(rho_raw), rho_j, them.mass, grad)
         + viscosity_term(viscosity, rho_i, rho_j, them.mass, x_ij, grad, me.velocity - them.velocity, h);
}

// The forces stage ("simulation"): SPH pressure and viscosity, gravity, the force field and
// the brush; then the speed clamp and the walls. The new velocity of a cell with mass.
vecD forces_velocity(ivecD cell, Cell me) {
    float rho = density_at(cell);
    float rho_i = max(rho, DENSITY_FLOOR * rest_density);
    float p_i = equation_of_state(rho);
    precise vecD accel = gravity + load_force(cell)
               + brush_force(vecD(cell) + 0.5 + me.offset, me.velocity, brush_centre, brush_shape.x, brush_shape.y,
                             brush_velocity);
    StencilMask solid_cells = EMPTY_MASK;
    for (int row = 0; row < STENCIL_ROWS; row++) {  // in mirror pairs (grid.glsl)
        int k = row_middle(row);
        accel += neighbour_acceleration(cell, me, k, p_i, rho_i, solid_cells);
        accel += neighbour_acceleration(cell, me, k + 1, p_i, rho_i, solid_cells)
               + neighbour_acceleration(cell, me, k - 1, p_i, rho_i, solid_cells);
#if STENCIL_RADIUS == 2
        accel += neighbour_acceleration(cell, me, k + 2, p_i, rho_i, solid_cells)
               + neighbour_acceleration(cell, me, k - 2, p_i, rho_i, solid_cells);
#endif
    }
    vecD displacement = clamp_displacement(dt * (me.velocity + dt * accel));
    return confine_to_fluid(me.offset, displacement, solid_cells) / dt;
}

// What one neighbour's moved box gives a cell: mass, and mass-weighted position, velocity, colour.
struct Share {
    float mass;
    vecD offset;
    vecD velocity;
    vec3 colour;
};

Share box_share(ivecD cell, int k) {
    ivecD d = stencil_offset(k);
    Cell them = moved_at(cell + d);
    if (them.mass <= 0.0) return Share(0.0, vecD(0.0), vecD(0.0), vec3(0.0));
    vecD centre = them.offset + dt * them.velocity;
    float fraction = 1.0;
    vecD middle;
    for (int axis = 0; axis < DIMENSIONS; axis++) {
        vec2 overlap = box_overlap(centre[axis], float(-d[axis]), diffusion_radius);
        fraction *= overlap[0];
        middle[axis] = overlap[1];
    }
    float share = fraction * them.mass;
    return Share(share, share * middle, share * them.velocity, share * them.colour);
}

Share add(Share a, Share b) {
    return Share(a.mass + b.mass, a.offset + b.offset, a.velocity + b.velocity, a.colour + b.colour);
}

// Reintegration: the parts of the neighbours' moved boxes that overlap this cell: mass,
// and mass-weighted position, velocity and colour, in mirror pairs (grid.glsl).
Cell gather(ivecD cell) {
    precise Share total = Share(0.0, vecD(0.0), vecD(0.0), vec3(0.0));
    for (int row = 0; row < STENCIL_ROWS; row++) {
        int k = row_middle(row);
        total = add(total, box_share(cell, k));
        total = add(total, add(box_share(cell, k + 1), box_share(cell, k - 1)));
#if STENCIL_RADIUS == 2
        total = add(total, add(box_share(cell, k + 2), box_share(cell, k - 2)));
#endif
    }
    if (total.mass <= 0.0) return EMPTY_CELL;
    return Cell(clamp(total.offset / total.mass, -0.5, 0.5), total.velocity / total.mass, total.mass,
                total.colour / total.mass);
}
