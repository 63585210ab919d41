// Density pass ("kernel" estimator only): rho_i = sum_j m_j W(|x_i - x_j|, h).
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"
#include "include/column.glsl"

void main() {
    ivecD first = this_column();
    if (first.x >= 0) store_density_column(first);
}
