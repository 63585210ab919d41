// The speed clamp and the walls: twins of the functions of the same names in
// reflow/sim/reference.py. They bound the displacement dt*v so that the moved box
// stays inside the stencil and touches no solid cell: that is what makes the
// gather conserve mass exactly.

uniform float diffusion_radius;
uniform float max_reach;  // min(dt * max_speed, R - r - SAFETY_MARGIN)

vec2 clamp_displacement(vec2 displacement) {
    return clamp(displacement, -max_reach, max_reach);
}

// Whether the box [lo, hi] (own-centre coordinates) reaches the cell at offset n.
bool box_overlaps_cell(vec2 lo, vec2 hi, ivec2 n) {
    const float tol = 0.5 * SAFETY_MARGIN;
    vec2 nf = vec2(n);
    return all(greaterThan(hi, nf - 0.5 - tol)) && all(lessThan(lo, nf + 0.5 + tol));
}

// Displacement along axis at which the box stops a margin short of cell n.
float wall_limit(ivec2 n, int axis, vec2 offset) {
    float r = diffusion_radius;
    return n[axis] > 0 ? float(n[axis]) - 0.5 - r - offset[axis] - SAFETY_MARGIN
                       : float(n[axis]) + 0.5 + r - offset[axis] + SAFETY_MARGIN;
}

// 1. along each axis, stop short of every solid cell in line with the cell;
// 2. a box that reaches another solid cell retreats along its cheaper axis;
// 3. a box still touching a solid cell is confined to its own cell.
vec2 confine_to_fluid(vec2 offset, vec2 s, uint solid_bits) {
    if (solid_bits == 0u) return s;
    float r = diffusion_radius;
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        ivec2 n = ivec2(dx, dy);
        if ((solid_bits & stencil_bit(n)) == 0u || (dx != 0) == (dy != 0)) continue;
        int axis = dx != 0 ? 0 : 1;
        float bound = wall_limit(n, axis, offset);
        s[axis] = n[axis] > 0 ? min(s[axis], bound) : max(s[axis], bound);
    }
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        ivec2 n = ivec2(dx, dy);
        if ((solid_bits & stencil_bit(n)) == 0u || dx == 0 || dy == 0) continue;
        if (!box_overlaps_cell(offset + s - r, offset + s + r, n)) continue;
        float limit_x = wall_limit(n, 0, offset);
        float limit_y = wall_limit(n, 1, offset);
        if (abs(s.x - limit_x) <= abs(s.y - limit_y)) s.x = limit_x; else s.y = limit_y;
    }
    bool touching = false;
    for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
    for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
        ivec2 n = ivec2(dx, dy);
        if ((solid_bits & stencil_bit(n)) != 0u && (dx != 0 || dy != 0))
            touching = touching || box_overlaps_cell(offset + s - r, offset + s + r, n);
    }
    vec2 own = clamp(s, -0.5 + r - offset + SAFETY_MARGIN, 0.5 - r - offset - SAFETY_MARGIN);
    return touching ? own : s;
}
