// Reintegration pass: every cell gathers its neighbours' moved boxes.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"
#include "include/column.glsl"

void main() {
    ivecD first = this_column();
    if (first.x >= 0) store_gather_column(first);
}
