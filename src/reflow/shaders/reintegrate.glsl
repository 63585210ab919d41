// Reintegration pass: every cell gathers its neighbours' moved boxes.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"

void main() {
    ivecD cell = this_cell();
    if (cell.x < 0) return;
    store_cell(cell, gather(cell));
}
