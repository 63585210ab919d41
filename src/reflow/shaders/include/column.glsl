// The stages of step.glsl for a column of COLUMN cells along the last axis (y in 2D, z in 3D):
// one invocation of the separate passes each. The invocation walks the planes across that axis
// that its column's stencils cover, loads each plane's cells once, and adds their terms to every
// cell of the column within the stencil's reach: a plane of neighbours is read once a column,
// not once a cell (BENCHMARKS.md). Each cell's sum takes its terms in step.glsl's order (plane
// by plane, row by row, the middle and then each mirror pair; grid.glsl), so the results are
// step.glsl's bit for bit. Each function stores its cells' results (layout.glsl).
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

void store_density_column(ivecD first) {
#if COLUMN == 1
    Cell cell = state_at(first);
    store_density(first, cell.mass > 0.0 ? sph_density(first, cell) : 0.0);
#else
    Cell me[RING];
    precise float rho[RING];
    for (int j = 0; j < RING; j++) {
        me[j] = EMPTY_CELL;
        rho[j] = 0.0;
    }
    for (int p = -STENCIL_RADIUS; p < COLUMN + STENCIL_RADIUS; p++) {
        me[RING - 1] = p + STENCIL_RADIUS < COLUMN ? state_at(along_last(first, p + STENCIL_RADIUS)) : EMPTY_CELL;
        rho[RING - 1] = 0.0;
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
                rho[j] += density_term(me[j], dj, mid);
                rho[j] += density_term(me[j], dj + dx, right) + density_term(me[j], dj - dx, left);
#if STENCIL_RADIUS == 2
                rho[j] += density_term(me[j], dj + 2 * dx, right2) + density_term(me[j], dj - 2 * dx, left2);
#endif
            }
        }
        ivecD done = along_last(first, p - STENCIL_RADIUS);
        if (p >= STENCIL_RADIUS && in_domain(done)) store_density(done, me[0].mass > 0.0 ? rho[0] : 0.0);
        for (int j = 0; j < RING - 1; j++) {
            me[j] = me[j + 1];
            rho[j] = rho[j + 1];
        }
    }
#endif
}

void store_forces_column(ivecD first) {
#if COLUMN == 1
    Cell moved = state_at(first);
    moved.velocity = moved.mass > 0.0 ? forces_velocity(first, moved) : vecD(0.0);
    store_moved(first, moved);
#else
    const Forcing NO_FORCING = Forcing(EMPTY_CELL, vec2(0.0), vecD(0.0));
    precise Forcing f[RING];
    StencilMask solid_cells[RING];
    for (int j = 0; j < RING; j++) {
        f[j] = NO_FORCING;
        solid_cells[j] = EMPTY_MASK;
    }
    for (int p = -STENCIL_RADIUS; p < COLUMN + STENCIL_RADIUS; p++) {
        ivecD entering = along_last(first, p + STENCIL_RADIUS);
        f[RING - 1] = p + STENCIL_RADIUS < COLUMN && in_domain(entering) ? start_forcing(entering, state_at(entering))
                                                                        : NO_FORCING;
        solid_cells[RING - 1] = EMPTY_MASK;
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
                f[j].accel += neighbour_acceleration(f[j], k, mid, solid_cells[j]);
                f[j].accel += neighbour_acceleration(f[j], k + 1, right, solid_cells[j])
                            + neighbour_acceleration(f[j], k - 1, left, solid_cells[j]);
#if STENCIL_RADIUS == 2
                f[j].accel += neighbour_acceleration(f[j], k + 2, right2, solid_cells[j])
                            + neighbour_acceleration(f[j], k - 2, left2, solid_cells[j]);
#endif
            }
        }
        ivecD done = along_last(first, p - STENCIL_RADIUS);
        if (p >= STENCIL_RADIUS && in_domain(done)) {
            Cell moved = f[0].me;
            moved.velocity = moved.mass > 0.0 ? forced_velocity(f[0], solid_cells[0]) : vecD(0.0);
            store_moved(done, moved);
        }
        for (int j = 0; j < RING - 1; j++) {
            f[j] = f[j + 1];
            solid_cells[j] = solid_cells[j + 1];
        }
    }
#endif
}

void store_gather_column(ivecD first) {
#if COLUMN == 1
    store_cell(first, gather(first));
#else
    precise Share total[RING];
    for (int j = 0; j < RING; j++) total[j] = NO_SHARE;
    for (int p = -STENCIL_RADIUS; p < COLUMN + STENCIL_RADIUS; p++) {
        total[RING - 1] = NO_SHARE;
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
                total[j] = add(total[j], box_share(mid, k));
                total[j] = add(total[j], add(box_share(right, k), box_share(left, k)));
#if STENCIL_RADIUS == 2
                total[j] = add(total[j], add(box_share(right2, k), box_share(left2, k)));
#endif
            }
        }
        ivecD done = along_last(first, p - STENCIL_RADIUS);
        if (p >= STENCIL_RADIUS && in_domain(done)) store_cell(done, gathered_cell(total[0]));
        for (int j = 0; j < RING - 1; j++) total[j] = total[j + 1];
    }
#endif
}
