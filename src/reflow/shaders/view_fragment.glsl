// The viewer's picture: every pixel finds its cell and colours it with include/shade.glsl,
// reading the state buffers where the passes left them (nothing is copied or read back).
// Outside the grid's rectangle (letterboxing) it draws the background.
#define FRAGMENT_STAGE 1
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"
#include "include/colormap.glsl"
#include "include/shade.glsl"

uniform vec4 viewport;    // the grid's rectangle in the framebuffer: (x, y, width, height) in pixels
uniform vec3 background;  // colour around the grid
uniform vec4 cursor;      // the brush's outline: centre (x, y) and radius in cells; drawn where w > 0

out vec4 fragment_colour;

void main() {
    vec2 at = (gl_FragCoord.xy - viewport.xy) / viewport.zw * vec2(grid_size);  // in cells
    ivec2 cell = ivec2(floor(at));
    if (!in_domain(cell)) {
        fragment_colour = vec4(background, 1.0);
        return;
    }
    vec3 colour = clamp(shade(cell), 0.0, 1.0);
    if (cursor.w > 0.0) {
        float pixel = float(grid_size.x) / viewport.z;  // a pixel's width in cells
        if (abs(length(at - cursor.xy) - cursor.z) < pixel) colour = mix(colour, vec3(1.0), 0.6);
    }
    fragment_colour = vec4(colour, 1.0);
}
