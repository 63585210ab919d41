// Forces pass (the thesis's "simulation"): writes every cell's new velocity.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"

void main() {
    ivecD cell = this_cell();
    if (cell.x < 0) return;
    Cell me = load_cell(cell);
    me.velocity = me.mass > 0.0 ? forces_velocity(cell, me) : vecD(0.0);
    store_moved(cell, me);
}
