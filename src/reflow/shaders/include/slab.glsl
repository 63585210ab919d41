// A slab of a grid split along its slowest axis between MPI ranks (reflow/parallel): this
// grid holds the whole grid's rows from slab_origin on, and its first halo_rows.x and last
// halo_rows.y rows are copies of the neighbouring ranks' cells. On a whole grid both are 0, so
// every cell is owned and whole-grid coordinates are its own.
uniform int slab_origin;
uniform ivec2 halo_rows;

// The cell's coordinates in the whole grid.
ivecD whole_grid_cell(ivecD cell) {
    cell[DIMENSIONS - 1] += slab_origin;
    return cell;
}

// Whether this grid owns the cell rather than holding a copy of a neighbour's.
bool is_owned(ivecD cell) {
    int row = cell[DIMENSIONS - 1];
    return row >= halo_rows.x && row < grid_size[DIMENSIONS - 1] - halo_rows.y;
}
