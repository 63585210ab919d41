// The stages of step.glsl for a column of COLUMN cells along the last axis (y in 2D, z in 3D):
// one invocation of the separate passes each. The invocation walks the planes across that axis
// that its column's stencils cover, loads each plane's cells once, and adds their terms to every
// cell of the column within the stencil's reach: a plane of neighbours is read once a column,
// not once a cell (BENCHMARKS.md). Each cell's sum takes its terms in step.glsl's order (plane
// by plane, row by row, the middle and then each mirror pair; grid.glsl), so the results are
// step.glsl's bit for bit.
//
// Each stage is a ring of partial sums (per-invocation globals, so that a pass can run the three
// stages plane by plane side by side: streamed.glsl) that *_start empties and *_plane advances by
// one plane; the pass including this file says where a finished cell's result goes:
//   void density_done(ivecD cell, float rho)   void moved_done(ivecD cell, Cell moved)
//   void gathered_done(ivecD cell, Cell c)
// (global_access.glsl: to global memory, for the cells in the grid).
//
// While plane p (relative to the column's first cell) is read, ring slot j holds the column's
// cell p - R + j; slot 0's cell then has all its planes, and the next plane's cell enters at the
// top. A column of one (the thesis's fragment passes) runs step.glsl's functions as they are.
// Slots whose cell lies outside the column (at its ends) sum terms that are never stored:
// cheaper than a test per slot on a CPU renderer that cannot tell the test is uniform.

const int PLANE_ROWS = STENCIL_ROWS / STENCIL_WIDTH;  // the stencil's rows in a plane: 1 in 2D, W in 3D
const int RING = STENCIL_WIDTH;

ivecD along_last(ivecD cell, int steps) {
    cell[LAST_AXIS] += steps;
    return cell;
}

// The offset within a plane of row `row`'s cell dx, from the column: (dx[, dy], 0).
ivecD plane_offset(int row, int dx) {
    ivecD d = stencil_offset(row_middle(row));
    d.x = dx;
    d[LAST_AXIS] = 0;
    return d;
}

// The stencil index of offset d (grid.glsl's stencil_offset inverted).
int stencil_index(ivecD d) {
    int k = 0;
    for (int axis = LAST_AXIS; axis >= 0; axis--) k = k * STENCIL_WIDTH + d[axis] + STENCIL_RADIUS;
    return k;
}

// The offset from ring slot j's cell to a cell `d` across plane p: d with the planes' distance.
ivecD from_slot(ivecD d, int j) {
    d[LAST_AXIS] = STENCIL_RADIUS - j;
    return d;
}

// --- Density ---

Cell density_me[RING];
precise float density_sum[RING];

void density_start() {
    for (int j = 0; j < RING; j++) {
        density_me[j] = EMPTY_CELL;
        density_sum[j] = 0.0;
    }
}

// Plane p of a column of `cells` cells from `first`: its cell p + R enters, cell p - R is done.
void density_plane(ivecD first, int p, int cells) {
    density_me[RING - 1] = p + STENCIL_RADIUS < cells ? state_at(along_last(first, p + STENCIL_RADIUS)) : EMPTY_CELL;
    density_sum[RING - 1] = 0.0;
    ivecD plane = along_last(first, p);
    for (int row = 0; row < PLANE_ROWS; row++) {
        ivecD d = plane_offset(row, 0);
        ivecD dx = plane_offset(row, 1) - d;
        Cell mid = state_at(plane + d), right = state_at(plane + d + dx), left = state_at(plane + d - dx);
#if STENCIL_RADIUS == 2
        Cell right2 = state_at(plane + d + 2 * dx), left2 = state_at(plane + d - 2 * dx);
#endif
        for (int j = 0; j < RING; j++) {
            ivecD dj = from_slot(d, j);
            density_sum[j] += density_term(density_me[j], dj, mid);
            density_sum[j] += density_term(density_me[j], dj + dx, right) + density_term(density_me[j], dj - dx, left);
#if STENCIL_RADIUS == 2
            density_sum[j] += density_term(density_me[j], dj + 2 * dx, right2)
                            + density_term(density_me[j], dj - 2 * dx, left2);
#endif
        }
    }
    if (p >= STENCIL_RADIUS)
        density_done(along_last(first, p - STENCIL_RADIUS), density_me[0].mass > 0.0 ? density_sum[0] : 0.0);
    for (int j = 0; j < RING - 1; j++) {
        density_me[j] = density_me[j + 1];
        density_sum[j] = density_sum[j + 1];
    }
}

// --- Forces ---

precise Forcing forcing[RING];
StencilMask forcing_solid[RING];  // each cell's solid neighbours

void forces_start() {
    for (int j = 0; j < RING; j++) {
        forcing[j] = Forcing(EMPTY_CELL, vec2(0.0), vecD(0.0));
        forcing_solid[j] = EMPTY_MASK;
    }
}

void forces_plane(ivecD first, int p, int cells) {
    ivecD entering = along_last(first, p + STENCIL_RADIUS);
    forcing[RING - 1] = p + STENCIL_RADIUS < cells && in_domain(entering) ? start_forcing(entering, state_at(entering))
                                                                         : Forcing(EMPTY_CELL, vec2(0.0), vecD(0.0));
    forcing_solid[RING - 1] = EMPTY_MASK;
    ivecD plane = along_last(first, p);
    for (int row = 0; row < PLANE_ROWS; row++) {
        ivecD d = plane_offset(row, 0);
        ivecD dx = plane_offset(row, 1) - d;
        Neighbour mid = neighbour_at(plane + d);
        Neighbour right = neighbour_at(plane + d + dx), left = neighbour_at(plane + d - dx);
#if STENCIL_RADIUS == 2
        Neighbour right2 = neighbour_at(plane + d + 2 * dx), left2 = neighbour_at(plane + d - 2 * dx);
#endif
        for (int j = 0; j < RING; j++) {
            int k = stencil_index(from_slot(d, j));
            forcing[j].accel += neighbour_acceleration(forcing[j], k, mid, forcing_solid[j]);
            forcing[j].accel += neighbour_acceleration(forcing[j], k + 1, right, forcing_solid[j])
                              + neighbour_acceleration(forcing[j], k - 1, left, forcing_solid[j]);
#if STENCIL_RADIUS == 2
            forcing[j].accel += neighbour_acceleration(forcing[j], k + 2, right2, forcing_solid[j])
                              + neighbour_acceleration(forcing[j], k - 2, left2, forcing_solid[j]);
#endif
        }
    }
    if (p >= STENCIL_RADIUS) {
        Cell moved = forcing[0].me;
        moved.velocity = moved.mass > 0.0 ? forced_velocity(forcing[0], forcing_solid[0]) : vecD(0.0);
        moved_done(along_last(first, p - STENCIL_RADIUS), moved);
    }
    for (int j = 0; j < RING - 1; j++) {
        forcing[j] = forcing[j + 1];
        forcing_solid[j] = forcing_solid[j + 1];
    }
}

// --- Reintegration ---

precise Share gathered[RING];

void gather_start() {
    for (int j = 0; j < RING; j++) gathered[j] = NO_SHARE;
}

void gather_plane(ivecD first, int p) {
    gathered[RING - 1] = NO_SHARE;
    ivecD plane = along_last(first, p);
    for (int row = 0; row < PLANE_ROWS; row++) {
        ivecD d = plane_offset(row, 0);
        ivecD dx = plane_offset(row, 1) - d;
        MovedBox mid = moved_box(moved_at(plane + d), d);
        MovedBox right = moved_box(moved_at(plane + d + dx), d + dx);
        MovedBox left = moved_box(moved_at(plane + d - dx), d - dx);
#if STENCIL_RADIUS == 2
        MovedBox right2 = moved_box(moved_at(plane + d + 2 * dx), d + 2 * dx);
        MovedBox left2 = moved_box(moved_at(plane + d - 2 * dx), d - 2 * dx);
#endif
        for (int j = 0; j < RING; j++) {
            float k = float(j - STENCIL_RADIUS);  // the receiver's plane, from the boxes' plane
            gathered[j] = add(gathered[j], box_share(mid, k));
            gathered[j] = add(gathered[j], add(box_share(right, k), box_share(left, k)));
#if STENCIL_RADIUS == 2
            gathered[j] = add(gathered[j], add(box_share(right2, k), box_share(left2, k)));
#endif
        }
    }
    if (p >= STENCIL_RADIUS) gathered_done(along_last(first, p - STENCIL_RADIUS), gathered_cell(gathered[0]));
    for (int j = 0; j < RING - 1; j++) gathered[j] = gathered[j + 1];
}

// --- The separate passes: a column of COLUMN cells an invocation ---

void store_density_column(ivecD first) {
#if COLUMN == 1
    Cell cell = state_at(first);
    density_done(first, cell.mass > 0.0 ? sph_density(first, cell) : 0.0);
#else
    density_start();
    for (int p = -STENCIL_RADIUS; p < COLUMN + STENCIL_RADIUS; p++) density_plane(first, p, COLUMN);
#endif
}

void store_forces_column(ivecD first) {
#if COLUMN == 1
    Cell moved = state_at(first);
    moved.velocity = moved.mass > 0.0 ? forces_velocity(first, moved) : vecD(0.0);
    moved_done(first, moved);
#else
    forces_start();
    for (int p = -STENCIL_RADIUS; p < COLUMN + STENCIL_RADIUS; p++) forces_plane(first, p, COLUMN);
#endif
}

void store_gather_column(ivecD first) {
#if COLUMN == 1
    gathered_done(first, gather(first));
#else
    gather_start();
    for (int p = -STENCIL_RADIUS; p < COLUMN + STENCIL_RADIUS; p++) gather_plane(first, p);
#endif
}
