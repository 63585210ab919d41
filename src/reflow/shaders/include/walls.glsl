// The speed clamp and the walls: twins of the functions of the same names in
// reflow/sim/reference.py (but nonzero_axes, a list comprehension there). They bound the displacement dt*v so that the moved box
// stays inside the stencil and touches no solid cell: that is what makes the
// gather conserve mass exactly.

uniform float diffusion_radius;
uniform float max_reach;  // Params.max_reach: min(dt * max_speed, R - r - SAFETY_MARGIN)

vecD clamp_displacement(vecD displacement) {
    return clamp(displacement, -max_reach, max_reach);
}

// Whether the box [lo, hi] (own-centre coordinates) reaches the cell at offset n.
bool box_overlaps_cell(vecD lo, vecD hi, ivecD n) {
    const float tol = 0.5 * SAFETY_MARGIN;
    vecD nf = vecD(n);
    return all(greaterThan(hi, nf - 0.5 - tol)) && all(lessThan(lo, nf + 0.5 + tol));
}

// Whether the box moved from offset by s passes through the cell at offset n: it overlaps the
// cell during the move and ends beyond it (a wall one cell thick crossed in one step), past its
// far side along an axis where n is not zero, or (in 3D) out of a side it shares with the box's
// own row, as from the edge cell (1, 1, 0) into (1, 1, 1) across a diagonal wall. Along each
// axis the box overlaps the cell while the displacement lies in (lo, hi).
bool box_passes_cell(vecD offset, vecD s, ivecD n) {
    float r = diffusion_radius;
    float enter = 0.0, leave = 1.0;
    bool beyond = false, out_along_row = false;
    for (int axis = 0; axis < DIMENSIONS; axis++) {
        float lo = float(n[axis]) - 0.5 - r - offset[axis];
        float hi = float(n[axis]) + 0.5 + r - offset[axis];
        if (s[axis] == 0.0) {
            if (lo >= 0.0 || hi <= 0.0) return false;
        } else {
            float t_lo = lo / s[axis], t_hi = hi / s[axis];
            enter = max(enter, min(t_lo, t_hi));
            leave = min(leave, max(t_lo, t_hi));
            if (n[axis] != 0) beyond = beyond || (n[axis] > 0 ? s[axis] >= hi : s[axis] <= lo);
            else out_along_row = out_along_row || s[axis] >= hi || s[axis] <= lo;
        }
    }
    return (beyond || out_along_row) && enter < leave;
}

// Displacement along axis at which the box stops a margin short of cell n.
float wall_limit(ivecD n, int axis, vecD offset) {
    float r = diffusion_radius;
    return n[axis] > 0 ? float(n[axis]) - 0.5 - r - offset[axis] - SAFETY_MARGIN
                       : float(n[axis]) + 0.5 + r - offset[axis] + SAFETY_MARGIN;
}

// How many components of n are not zero: 1 for the cells in line with the centre.
int nonzero_axes(ivecD n) {
    return DIMENSIONS - int(dot(vecD(equal(n, ivecD(0))), vecD(1.0)));
}

// 1. along each axis, stop short of every solid cell in line with the cell;
// 2. a box that reaches or passes through another solid cell retreats along its cheapest axis,
//    every retreat judged against step 1's displacement, so that their order (and a mirror
//    image's) does not matter;
// 3. a box still touching or passing through a solid cell (step 2's retreats, each judged alone,
//    can together send it through one: in 3D, back down into a layer it had left) is confined to
//    its own cell.
vecD confine_to_fluid(vecD offset, vecD s, StencilMask solid_cells) {
    if (solid_cells == EMPTY_MASK) return s;
    float r = diffusion_radius;
    for (int k = 0; k < STENCIL_CELLS; k++) {
        ivecD n = stencil_offset(k);
        if (!mask_has(solid_cells, k) || nonzero_axes(n) != 1) continue;
        int axis = n.x != 0 ? 0 : (n.y != 0 ? 1 : DIMENSIONS - 1);  // (in range even where unreachable, for unrolling)
        float bound = wall_limit(n, axis, offset);
        s[axis] = n[axis] > 0 ? min(s[axis], bound) : max(s[axis], bound);
    }
    vecD retreated = s;
    for (int k = 0; k < STENCIL_CELLS; k++) {
        ivecD n = stencil_offset(k);
        if (!mask_has(solid_cells, k) || nonzero_axes(n) < 2) continue;
        if (!box_overlaps_cell(offset + s - r, offset + s + r, n) && !box_passes_cell(offset, s, n)) continue;
        int cheapest = 0;
        float cost = 1e30;
        for (int axis = 0; axis < DIMENSIONS; axis++) {
            float c = abs(s[axis] - wall_limit(n, axis, offset));
            // costs within the margin are equal (the first axis wins): step 1 leaves exact ties
            // that float32 and float64 would otherwise break apart differently
            if (n[axis] != 0 && c < cost - SAFETY_MARGIN) {
                cheapest = axis;
                cost = c;
            }
        }
        float bound = wall_limit(n, cheapest, offset);
        retreated[cheapest] = n[cheapest] > 0 ? min(retreated[cheapest], bound) : max(retreated[cheapest], bound);
    }
    s = retreated;
    bool touching = false;
    for (int k = 0; k < STENCIL_CELLS; k++) {
        if (mask_has(solid_cells, k) && k != STENCIL_CENTRE)
            touching = touching || box_overlaps_cell(offset + s - r, offset + s + r, stencil_offset(k))
                    || box_passes_cell(offset, s, stencil_offset(k));
    }
    vecD own = clamp(s, -0.5 + r - offset + SAFETY_MARGIN, 0.5 - r - offset - SAFETY_MARGIN);
    return touching ? own : s;
}
