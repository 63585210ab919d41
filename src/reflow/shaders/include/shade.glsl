// The colour of a cell in each render mode: shared by render.glsl (sim.render(), a compute
// pass writing one pixel a cell) and view_fragment.glsl (the viewer's window), so both
// show the same picture. The fields it draws have numpy twins in reflow/render/fields.py.
// Needs grid.glsl, layout.glsl, step.glsl (with its accessors) and colormap.glsl included before it.

// Indices into RENDER_MODES of reflow/sim/simulation.py.
const int MODE_COLOUR = 0, MODE_DENSITY = 1, MODE_SPEED = 2, MODE_VORTICITY = 3, MODE_PRESSURE = 4;
const vec3 SOLID_COLOUR = vec3(0.35, 0.36, 0.4);

uniform int mode;
uniform int colormap_index;  // into COLORMAP_NAMES of reflow/render/colormap.py
uniform float scale;         // value drawn at the top of the colour map (vorticity: +scale; -scale at the bottom)

bool has_fluid(ivec2 cell) {
    return load_mass(cell) > 0.0;  // obstacle and outside cells hold no mass
}

// Derivative of the velocity along `axis` (a unit step) at a fluid cell: the central
// difference between the neighbours on either side where both hold fluid; where only
// one does, the one-sided difference with the cell itself; zero where neither does.
// Empty, solid and outside cells carry no velocity of the fluid, so they are never
// differenced against.
vec2 velocity_derivative(ivec2 cell, ivec2 axis) {
    ivec2 ahead = has_fluid(cell + axis) ? cell + axis : cell;
    ivec2 behind = has_fluid(cell - axis) ? cell - axis : cell;
    if (ahead == behind) return vec2(0.0);
    float spacing = float(dot(ahead - behind, axis));  // 1 or 2 cells
    return (load_cell(ahead).velocity - load_cell(behind).velocity) / spacing;
}

// z-curl dvy/dx - dvx/dy, positive for counter-clockwise rotation.
float vorticity(ivec2 cell) {
    return velocity_derivative(cell, ivec2(1, 0)).y - velocity_derivative(cell, ivec2(0, 1)).x;
}

// The density that the forces pass would see now (the density buffer holds the state
// before the last reintegration).
float current_density(ivec2 cell, Cell me) {
#if DENSITY_ESTIMATOR_KERNEL
    return sph_density(cell, me);
#else
    return me.mass;
#endif
}

// The cell's colour (not yet clamped to [0, 1]).
vec3 shade(ivec2 cell) {
    if (is_solid(cell)) return SOLID_COLOUR;
    Cell c = load_cell(cell);
    float fill = clamp(c.mass / rest_density, 0.0, 1.0);
    if (mode == MODE_COLOUR) return c.colour * fill;
    if (c.mass <= 0.0) return vec3(0.0);
    if (mode == MODE_DENSITY) return colormap(colormap_index, c.mass / scale);
    if (mode == MODE_SPEED) return colormap(colormap_index, length(c.velocity) / scale) * sqrt(fill);
    if (mode == MODE_VORTICITY) return colormap(colormap_index, 0.5 + 0.5 * vorticity(cell) / scale);
    return colormap(colormap_index, equation_of_state(current_density(cell, c)) / scale);
}
