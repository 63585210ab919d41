// Rendering: one RGBA8 pixel per cell, packed into a uint, drawn from the state.
// The colouring itself is include/shade.glsl, shared with the viewer's window.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"
#include "include/colormap.glsl"
#include "include/shade.glsl"

layout(std430, binding = 6) restrict writeonly buffer Pixels { uint pixels[]; };

void main() {
    ivec2 cell = this_cell();
    if (cell.x < 0) return;
    pixels[cell_index(cell)] = packUnorm4x8(vec4(clamp(shade(cell), 0.0, 1.0), 1.0));
}
