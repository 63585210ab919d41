// The colour of a cell in each render mode: shared by render.glsl (sim.render() and, in 3D,
// sim.render_slice(): a compute pass writing one pixel a cell of the plane), raymarch.glsl
// (through include/volume.glsl) and view_fragment.glsl (the viewer's window), so all of them
// show the same picture. The fields it draws have numpy twins in reflow/render/fields.py.
// Needs grid.glsl, layout.glsl, step.glsl (with its accessors) and colormap.glsl included before it.

// Indices into RENDER_MODES of reflow/render/shading.py.
const int MODE_COLOUR = 0, MODE_DENSITY = 1, MODE_SPEED = 2, MODE_VORTICITY = 3, MODE_PRESSURE = 4;
const vec3 SOLID_COLOUR = vec3(0.35, 0.36, 0.4);

uniform int mode;
uniform int colormap_index;  // into COLORMAP_NAMES of reflow/render/colormap.py
uniform float scale;         // value drawn at the top of the colour map (vorticity: +scale; -scale at the bottom)
uniform float lattice_density;  // Params.lattice_density: the density of a lattice of cells of unit mass

// The density of a lattice of cells like this one (its mass times lattice_density): what "density"
// draws, and over rest_density how full the cell is, so that a cell of Params.rest_mass, fluid at
// rest, draws as full (with the "cell" estimator, the cell's mass).
float lattice_mass_density(Cell c) {
    return c.mass * lattice_density;
}

// How full the cell is: 1 from the rest density up.
float fullness(Cell c) {
    return clamp(lattice_mass_density(c) / rest_density, 0.0, 1.0);
}

// The plane a flat picture shows: the grid itself in 2D; in 3D the slice normal to axis
// slice_axis (0: x, 1: y, 2: z) at cell slice_index of that axis, seen from the axis's positive
// side as the orbit camera sees it (reflow/render/camera.py): z from the front (columns x, rows y),
// x from the right (columns -z, rows y), y from above (columns x, rows -z). Its vorticity is then
// the curl's component along the axis, positive where the picture turns counter-clockwise.
#if DIMENSIONS == 3
uniform int slice_axis;
uniform int slice_index;
#else
const int slice_axis = 2;  // the 2D curl is the z component
#endif

ivec2 plane_size() {
#if DIMENSIONS == 3
    if (slice_axis == 0) return grid_size.zy;
    if (slice_axis == 1) return grid_size.xz;
    return grid_size.xy;
#else
    return grid_size;
#endif
}

// The cell that pixel p of the plane's picture shows (row 0 at the bottom).
ivecD plane_cell(ivec2 p) {
#if DIMENSIONS == 3
    if (slice_axis == 0) return ivec3(slice_index, p.y, grid_size.z - 1 - p.x);
    if (slice_axis == 1) return ivec3(p.x, slice_index, grid_size.z - 1 - p.y);
    return ivec3(p, slice_index);
#else
    return p;
#endif
}

ivecD unit_step(int axis) {
    ivecD e = ivecD(0);
    e[axis] = 1;
    return e;
}

bool has_fluid(ivecD cell) {
    return load_mass(cell) > 0.0;  // obstacle and outside cells hold no mass
}

// Derivative of the velocity along `axis` (a unit step) at a fluid cell: the central
// difference between the neighbours on either side where both hold fluid; where only
// one does, the one-sided difference with the cell itself; zero where neither does.
// Empty, solid and outside cells carry no velocity of the fluid, so they are never
// differenced against.
vecD velocity_derivative(ivecD cell, ivecD axis) {
    ivecD ahead = has_fluid(cell + axis) ? cell + axis : cell;
    ivecD behind = has_fluid(cell - axis) ? cell - axis : cell;
    if (ahead == behind) return vecD(0.0);
    float spacing = float(dot(ahead - behind, axis));  // 1 or 2 cells
    return (load_cell(ahead).velocity - load_cell(behind).velocity) / spacing;
}

// The curl's component along slice_axis n: dv_b/da - dv_a/db with (a, b, n) in cyclic order,
// so in 2D the z-curl dvy/dx - dvx/dy, positive for counter-clockwise rotation. It differences
// only along the plane, within it.
float vorticity(ivecD cell) {
    int a = (slice_axis + 1) % 3, b = (slice_axis + 2) % 3;
    return velocity_derivative(cell, unit_step(a))[b] - velocity_derivative(cell, unit_step(b))[a];
}

// The density that the forces pass would see now (the density buffer holds the state
// before the last reintegration).
float current_density(ivecD cell, Cell me) {
#if DENSITY_ESTIMATOR_KERNEL
    return sph_density(cell, me);
#else
    return me.mass;
#endif
}

// The colour of a cell holding fluid in the mode, before any dimming by how full it is.
vec3 mode_colour(ivecD cell, Cell c) {
    if (mode == MODE_COLOUR) return c.colour;
    if (mode == MODE_DENSITY) return colormap(colormap_index, lattice_mass_density(c) / scale);
    if (mode == MODE_SPEED) return colormap(colormap_index, length(c.velocity) / scale);
    if (mode == MODE_VORTICITY) return colormap(colormap_index, 0.5 + 0.5 * vorticity(cell) / scale);
    return colormap(colormap_index, equation_of_state(current_density(cell, c)) / scale);
}

// The cell's colour in a flat picture (not yet clamped to [0, 1]): empty cells black, the dye
// and the speed dimmed where the cell is less than full.
vec3 shade(ivecD cell) {
    if (is_solid(cell)) return SOLID_COLOUR;
    Cell c = load_cell(cell);
    float fill = fullness(c);
    if (mode == MODE_COLOUR) return c.colour * fill;
    if (c.mass <= 0.0) return vec3(0.0);
    vec3 colour = mode_colour(cell, c);
    return mode == MODE_SPEED ? colour * sqrt(fill) : colour;
}
