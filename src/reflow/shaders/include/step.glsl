// The stages of a step for one cell, written against four accessors that the pass
// including this file defines first, so that the separate passes (global memory, a column of
// cells an invocation: column.glsl) and the fused pass (a shared-memory tile) run the very same
// physics:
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

// --- Density: rho_i = sum_j m_j W(|x_i - x_j|, h) ---

// The term of neighbour `them`, at offset d from the cell `me`.
float density_term(Cell me, ivecD d, Cell them) {
    vecD x_ij = me.offset - (vecD(d) + them.offset);
    return them.mass * kernel_w(length(x_ij), kernel_radius);
}

float density_term_at(ivecD cell, Cell me, int k) {
    ivecD d = stencil_offset(k);
    return density_term(me, d, state_at(cell + d));
}

// The density of a cell with mass, in mirror pairs (grid.glsl).
float sph_density(ivecD cell, Cell me) {
    precise float rho = 0.0;
    for (int row = 0; row < STENCIL_ROWS; row++) {
        int k = row_middle(row);
        rho += density_term_at(cell, me, k);
        rho += density_term_at(cell, me, k + 1) + density_term_at(cell, me, k - 1);
#if STENCIL_RADIUS == 2
        rho += density_term_at(cell, me, k + 2) + density_term_at(cell, me, k - 2);
#endif
    }
    return rho;
}

// --- Forces ("simulation"): SPH pressure and viscosity, gravity, the force field and the brush;
// then the speed clamp and the walls ---

// A neighbour as the forces stage sees it.
struct Neighbour {
    Cell cell;
    vec2 factors;  // pair_factors of its density (sph.glsl)
    bool solid;
};

Neighbour neighbour_at(ivecD cell) {
    return Neighbour(state_at(cell), pair_factors(density_at(cell)), solid_at(cell));
}

// A cell with mass in the forces stage: its state and pair factors, and the acceleration summed
// so far (floats only, so that it can be `precise`; its solid neighbours are kept beside it).
struct Forcing {
    Cell me;
    vec2 factors;
    vecD accel;
};

Forcing start_forcing(ivecD cell, Cell me) {
    // The cell centre's displacement first, then the offset: mirrored cells round alike.
    vecD from_brush = (vecD(cell) + 0.5 - brush_centre) + me.offset;
    vecD accel = gravity + load_force(cell)
               + brush_force(from_brush, me.velocity, brush_shape.x, brush_shape.y, brush_velocity);
    return Forcing(me, pair_factors(density_at(cell)), accel);
}

// The pressure and viscous acceleration of neighbour `them`, stencil offset k, on the cell `f`
// (zero for a solid, empty or coincident neighbour, and for the cell itself); records a solid
// neighbour in solid_cells.
vecD neighbour_acceleration(Forcing f, int k, Neighbour them, inout StencilMask solid_cells) {
    if (them.solid) {
        solid_cells = mask_with(solid_cells, k);
        return vecD(0.0);
    }
    if (k == STENCIL_CENTRE) return vecD(0.0);
    float h = kernel_radius;
    vecD x_ij = f.me.offset - (vecD(stencil_offset(k)) + them.cell.offset);
    float dist = length(x_ij);
    if (them.cell.mass <= 0.0 || dist <= MIN_DISTANCE || dist >= h) return vecD(0.0);
    vecD grad = kernel_dw(dist, h) / dist * x_ij;
    return pressure_term(f.factors[0], them.factors[0], them.cell.mass, grad)
         + viscosity_term(viscosity, f.factors[1], them.factors[1], them.cell.mass, x_ij, grad,
                          f.me.velocity - them.cell.velocity, h);
}

vecD acceleration_at(ivecD cell, Forcing f, int k, inout StencilMask solid_cells) {
    return neighbour_acceleration(f, k, neighbour_at(cell + stencil_offset(k)), solid_cells);
}

// The new velocity of a cell once every neighbour is summed.
vecD forced_velocity(Forcing f, StencilMask solid_cells) {
    vecD displacement = clamp_displacement(dt * (f.me.velocity + dt * f.accel));
    return confine_to_fluid(f.me.offset, displacement, solid_cells) / dt;
}

// The new velocity of a cell with mass, its neighbours in mirror pairs (grid.glsl).
vecD forces_velocity(ivecD cell, Cell me) {
    precise Forcing f = start_forcing(cell, me);
    StencilMask solid_cells = EMPTY_MASK;
    for (int row = 0; row < STENCIL_ROWS; row++) {
        int k = row_middle(row);
        f.accel += acceleration_at(cell, f, k, solid_cells);
        f.accel += acceleration_at(cell, f, k + 1, solid_cells) + acceleration_at(cell, f, k - 1, solid_cells);
#if STENCIL_RADIUS == 2
        f.accel += acceleration_at(cell, f, k + 2, solid_cells) + acceleration_at(cell, f, k - 2, solid_cells);
#endif
    }
    return forced_velocity(f, solid_cells);
}

// --- Reintegration: the parts of the neighbours' moved boxes that overlap a cell ---

// What one neighbour's moved box gives a cell: mass, and mass-weighted position, velocity, colour.
struct Share {
    float mass;
    vecD offset;
    vecD velocity;
    vec3 colour;
};

const Share NO_SHARE = Share(0.0, vecD(0.0), vecD(0.0), vec3(0.0));

Share add(Share a, Share b) {
    return Share(a.mass + b.mass, a.offset + b.offset, a.velocity + b.velocity, a.colour + b.colour);
}

// The moved box of neighbour `them`, at offset d from a receiving cell, with its overlaps with
// that cell along every axis but the last; along the last axis, its centre, so that one box
// serves every receiver in a line along that axis (column.glsl).
struct MovedBox {
    Cell cell;
    float fraction;     // the product of the overlaps along the axes before the last
    vecD middle;        // the overlaps' middles along those axes
    float centre_last;  // the box's centre along the last axis
};

MovedBox moved_box(Cell them, ivecD d) {
    vecD centre = them.offset + dt * them.velocity;
    float fraction = 1.0;
    vecD middle = vecD(0.0);
    for (int axis = 0; axis < LAST_AXIS; axis++) {
        vec2 overlap = box_overlap(centre[axis], float(-d[axis]), diffusion_radius);
        fraction *= overlap[0];
        middle[axis] = overlap[1];
    }
    return MovedBox(them, fraction, middle, centre[LAST_AXIS]);
}

// The box's share of the receiver at `k_last` along the last axis (relative to the box's cell).
Share box_share(MovedBox box, float k_last) {
    if (box.cell.mass <= 0.0) return NO_SHARE;
    vec2 overlap = box_overlap(box.centre_last, k_last, diffusion_radius);
    vecD middle = box.middle;
    middle[LAST_AXIS] = overlap[1];
    float share = box.fraction * overlap[0] * box.cell.mass;
    return Share(share, share * middle, share * box.cell.velocity, share * box.cell.colour);
}

Share box_share_at(ivecD cell, int k) {
    ivecD d = stencil_offset(k);
    return box_share(moved_box(moved_at(cell + d), d), float(-d[LAST_AXIS]));
}

// The cell that a gathered sum makes. Its means are of values within bounds, and are clamped to
// them only against rounding, which a sum of denormal masses can make large.
Cell gathered_cell(Share total) {
    if (total.mass <= 0.0) return EMPTY_CELL;
    float speed = max_reach / dt;
    return Cell(clamp(total.offset / total.mass, -0.5, 0.5), clamp(total.velocity / total.mass, -speed, speed),
                total.mass, clamp(total.colour / total.mass, 0.0, 1.0));
}

// A cell's new state: its neighbours' shares in mirror pairs (grid.glsl).
Cell gather(ivecD cell) {
    precise Share total = NO_SHARE;
    for (int row = 0; row < STENCIL_ROWS; row++) {
        int k = row_middle(row);
        total = add(total, box_share_at(cell, k));
        total = add(total, add(box_share_at(cell, k + 1), box_share_at(cell, k - 1)));
#if STENCIL_RADIUS == 2
        total = add(total, add(box_share_at(cell, k + 2), box_share_at(cell, k - 2)));
#endif
    }
    return gathered_cell(total);
}
