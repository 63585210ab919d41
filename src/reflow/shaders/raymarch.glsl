// The ray-marched picture of a 3D grid (sim.render() in 3D): one RGBA8 pixel per invocation,
// packed into a uint. The marching itself is include/volume.glsl, shared with the viewer's window.
#define PICTURE_PASS 1
#include "include/grid.glsl"
#include "include/layout.glsl"
#include "include/global_access.glsl"
#include "include/step.glsl"
#include "include/colormap.glsl"
#include "include/shade.glsl"
#include "include/volume.glsl"

layout(local_size_x = PICTURE_WORKGROUP, local_size_y = PICTURE_WORKGROUP) in;
layout(std430, binding = 6) restrict writeonly buffer Pixels { uint pixels[]; };

uniform ivec2 picture_size;

void main() {
    ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(pixel, picture_size))) return;
    vec2 ndc = (vec2(pixel) + 0.5) / vec2(picture_size) * 2.0 - 1.0;
    pixels[pixel.y * picture_size.x + pixel.x] = packUnorm4x8(vec4(clamp(march(ndc), 0.0, 1.0), 1.0));
}
