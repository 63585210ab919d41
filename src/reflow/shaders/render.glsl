// Rendering: one RGBA8 pixel per cell, packed into a uint, drawn from the state.
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/colormap.glsl"

const int MODE_COLOUR = 0, MODE_DENSITY = 1, MODE_SPEED = 2;
const vec3 SOLID_COLOUR = vec3(0.35, 0.36, 0.4);

layout(std430, binding = 6) restrict writeonly buffer Pixels { uint pixels[]; };

uniform int mode;
uniform float rest_density;
uniform float speed_scale;  // speed shown at the top of the colour map

vec3 shade(ivec2 cell) {
    if (is_solid(cell)) return SOLID_COLOUR;
    Cell c = load_cell(cell);
    float fill = clamp(c.mass / rest_density, 0.0, 1.0);
    if (mode == MODE_COLOUR) return c.colour * fill;
    if (c.mass <= 0.0) return vec3(0.0);
    if (mode == MODE_DENSITY) return colormap(0.5 * c.mass / rest_density);
    return colormap(length(c.velocity) / speed_scale) * sqrt(fill);
}

void main() {
    ivec2 cell = this_cell();
    if (cell.x < 0) return;
    pixels[cell_index(cell)] = packUnorm4x8(vec4(clamp(shade(cell), 0.0, 1.0), 1.0));
}
