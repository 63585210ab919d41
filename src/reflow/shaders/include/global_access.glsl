// step.glsl's accessors for the separate passes: the state straight from global memory; and
// where column.glsl's finished cells go: to global memory, for the cells in the grid.
// In the reintegration pass the motion buffer bound as input is the forces pass's output,
// so moved_at is the same load.

Cell state_at(ivecD cell) {
    return in_domain(cell) ? load_cell(cell) : EMPTY_CELL;
}

bool solid_at(ivecD cell) { return is_solid(cell); }

float density_at(ivecD cell) { return load_density(cell); }

Cell moved_at(ivecD cell) { return state_at(cell); }

void density_done(ivecD cell, float rho) {
    if (in_domain(cell)) store_density(cell, rho);
}

void moved_done(ivecD cell, Cell moved) {
    if (in_domain(cell)) store_moved(cell, moved);
}

void gathered_done(ivecD cell, Cell c) {
    if (in_domain(cell)) store_cell(cell, c);
}
