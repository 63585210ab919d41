// Rendering a flat picture: one RGBA8 pixel per cell of the plane (the grid in 2D, a slice in
// 3D), packed into a uint, drawn from the state. The colouring itself is include/shade.glsl,
// shared with the viewer's window.
#define PICTURE_PASS 1
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"
#include "include/colormap.glsl"
#include "include/shade.glsl"

layout(local_size_x = PICTURE_WORKGROUP, local_size_y = PICTURE_WORKGROUP) in;
layout(std430, binding = 6) restrict writeonly buffer Pixels { uint pixels[]; };

void main() {
    ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = plane_size();
    if (any(greaterThanEqual(pixel, size))) return;
    pixels[pixel.y * size.x + pixel.x] = packUnorm4x8(vec4(clamp(shade(plane_cell(pixel)), 0.0, 1.0), 1.0));
}
