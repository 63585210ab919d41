// The viewer's picture, read from the state buffers where the passes left them (nothing is
// copied or read back): a flat picture (the 2D grid, or a slice of a 3D one) whose every pixel
// finds its cell and colours it with include/shade.glsl, or in 3D the ray-marched view of
// include/volume.glsl, the same functions as sim.render()'s. Outside the picture's rectangle
// (letterboxing) it draws the background.
#define FRAGMENT_STAGE 1
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"
#include "include/colormap.glsl"
#include "include/shade.glsl"
#if DIMENSIONS == 3
#include "include/volume.glsl"
uniform bool show_volume;  // the ray-marched view rather than the slice
#else
uniform vec3 background;  // colour around the grid
#endif

uniform vec4 viewport;  // the picture's rectangle in the framebuffer: (x, y, width, height) in pixels
uniform vec4 cursor;    // the brush's outline: centre (x, y) and radius in cells; drawn where w > 0

out vec4 fragment_colour;

void main() {
    vec2 across = (gl_FragCoord.xy - viewport.xy) / viewport.zw;  // [0, 1] over the picture
    if (any(lessThan(across, vec2(0.0))) || any(greaterThanEqual(across, vec2(1.0)))) {
        fragment_colour = vec4(background, 1.0);
        return;
    }
#if DIMENSIONS == 3
    if (show_volume) {
        fragment_colour = vec4(clamp(march(across * 2.0 - 1.0), 0.0, 1.0), 1.0);
        return;
    }
#endif
    vec2 at = across * vec2(plane_size());  // in cells of the plane
    ivec2 pixel = min(ivec2(floor(at)), plane_size() - 1);  // at the far edge, rounding may reach the size
    vec3 colour = clamp(shade(plane_cell(pixel)), 0.0, 1.0);
    if (cursor.w > 0.0) {
        float pixel_width = float(plane_size().x) / viewport.z;  // in cells
        if (abs(length(at - cursor.xy) - cursor.z) < pixel_width) colour = mix(colour, vec3(1.0), 0.6);
    }
    fragment_colour = vec4(colour, 1.0);
}
