// Density pass ("kernel" estimator only): rho_i = sum_j m_j W(|x_i - x_j|, h).
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"

void main() {
    ivecD cell = this_cell();
    if (cell.x < 0) return;
    Cell me = load_cell(cell);
    store_density(cell, me.mass > 0.0 ? sph_density(cell, me) : 0.0);
}
