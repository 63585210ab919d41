// Density pass ("kernel" estimator only): rho_i = sum_j m_j W(|x_i - x_j|, h).
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/sph.glsl"

uniform float kernel_radius;

void main() {
    ivec2 cell = this_cell();
    if (cell.x < 0) return;
    Cell me = load_cell(cell);
    float rho = 0.0;
    if (me.mass > 0.0) {
        for (int dy = -STENCIL_RADIUS; dy <= STENCIL_RADIUS; dy++)
        for (int dx = -STENCIL_RADIUS; dx <= STENCIL_RADIUS; dx++) {
            ivec2 d = ivec2(dx, dy);
            ivec2 other = cell + d;
            if (!in_domain(other)) continue;
            Cell them = load_cell(other);
            vec2 x_ij = me.offset - (vec2(d) + them.offset);
            rho += them.mass * kernel_w(length(x_ij), kernel_radius);
        }
    }
    store_density(cell, rho);
}
