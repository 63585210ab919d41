// The ray-marched view of a 3D grid, shared by raymarch.glsl (sim.render()) and
// view_fragment.glsl (the viewer's window). A pinhole camera (reflow/render/camera.py gives
// its uniforms) casts a ray through each pixel; the ray walks the grid cell by cell (a voxel
// traversal, so that no cell is skipped or sampled twice) and composites front to back:
//   fluid:     each cell is a uniform absorbing medium whose colour is shade.glsl's mode_colour
//              and whose absorption is `opacity` per cell at the rest density (scaled by how
//              full the cell is, shade.glsl's fullness), so the light it lets through is
//              exp(-opacity * fullness * length);
//              lit by a light at the camera where the mass changes (the free surface), its normal
//              the mass gradient's direction; unlit inside the fluid, where the gradient vanishes;
//   obstacles: opaque, the same grey as in flat pictures, lit by the face the ray entered;
//   the rest:  the background, behind whatever the ray left of its transmittance.
// Needs shade.glsl included before it.

uniform vec3 camera_eye;      // in grid coordinates
uniform vec3 camera_forward;  // unit vector from the eye through the picture's centre
uniform vec3 camera_right;    // the picture's right edge is at forward + right
uniform vec3 camera_up;       // its top edge at forward + up
uniform vec3 background;
uniform float opacity;

const float AMBIENT = 0.35;          // of the light a surface facing away from the light still gets
const float OPAQUE = 1.0 / 1024.0;   // transmittance below which what lies behind no longer shows

vec3 camera_ray(vec2 ndc) {
    vec3 direction = normalize(camera_forward + ndc.x * camera_right + ndc.y * camera_up);
    // no zero component, so that every slab of the traversal has a finite crossing
    return mix(direction, vec3(1e-7), lessThan(abs(direction), vec3(1e-7)));
}

// Where the ray enters and leaves the box [0, grid_size]: (t_in, t_out), missing it when
// t_in > t_out; `axis` is the axis of the face it enters through.
vec2 ray_box(vec3 origin, vec3 direction, out int axis) {
    vec3 t0 = -origin / direction;
    vec3 t1 = (vec3(grid_size) - origin) / direction;
    vec3 near = min(t0, t1), far = max(t0, t1);
    axis = near.x >= near.y && near.x >= near.z ? 0 : (near.y >= near.z ? 1 : 2);
    return vec2(max(max(near.x, near.y), near.z), min(min(far.x, far.y), far.z));
}

// The light comes from just above and left of the camera, so that surfaces facing the viewer
// are lit and their curvature still shows.
vec3 light_direction() {
    return normalize(0.4 * normalize(camera_up) - 0.25 * normalize(camera_right) - camera_forward);
}

vec3 lit(vec3 colour, vec3 normal) {
    if (normal == vec3(0.0)) return colour;
    return colour * (AMBIENT + (1.0 - AMBIENT) * max(dot(normal, light_direction()), 0.0));
}

// The outward normal of the fluid's surface at a cell: against the mass gradient (central
// differences; obstacle and outside cells hold no mass); zero inside the fluid.
vec3 fluid_normal(ivec3 cell) {
    vec3 gradient;
    for (int axis = 0; axis < 3; axis++) {
        ivec3 e = unit_step(axis);
        gradient[axis] = load_mass(cell + e) - load_mass(cell - e);
    }
    return length(gradient) > 1e-3 * rest_density ? -normalize(gradient) : vec3(0.0);
}

// The colour seen through pixel ndc (in [-1, 1]^2 across the picture), not yet clamped.
vec3 march(vec2 ndc) {
    vec3 origin = camera_eye;
    vec3 direction = camera_ray(ndc);
    int entry_axis;
    vec2 span = ray_box(origin, direction, entry_axis);
    if (span.x > span.y || span.y <= 0.0) return background;
    float t = max(span.x, 0.0);
    ivec3 cell = clamp(ivec3(floor(origin + t * direction)), ivec3(0), grid_size - 1);
    ivec3 stride = ivec3(sign(direction));
    vec3 t_next = (vec3(cell) + max(vec3(stride), 0.0) - origin) / direction;  // the next crossing of each axis
    vec3 t_delta = abs(1.0 / direction);
    // of the face the ray came in through (the eye inside the box: facing the eye)
    vec3 face_normal = span.x > 0.0 ? -vec3(stride * unit_step(entry_axis)) : -direction;
    vec3 colour = vec3(0.0);
    float transmittance = 1.0;
    for (int k = 0; k < grid_size.x + grid_size.y + grid_size.z; k++) {
        int axis = t_next.x <= t_next.y && t_next.x <= t_next.z ? 0 : (t_next.y <= t_next.z ? 1 : 2);
        float t_exit = min(t_next[axis], span.y);
        if (is_solid(cell)) {
            colour += transmittance * lit(SOLID_COLOUR, face_normal);
            transmittance = 0.0;
            break;
        }
        Cell c = load_cell(cell);
        if (c.mass > 0.0) {
            float alpha = 1.0 - exp(-opacity * fullness(c) * (t_exit - t));
            colour += transmittance * alpha * lit(mode_colour(cell, c), fluid_normal(cell));
            transmittance *= 1.0 - alpha;
            if (transmittance < OPAQUE) break;
        }
        if (t_exit >= span.y) break;
        t = t_exit;
        cell[axis] += stride[axis];
        t_next[axis] += t_delta[axis];
        face_normal = -vec3(stride * unit_step(axis));
        if (!in_domain(cell)) break;
    }
    return colour + transmittance * background;
}
