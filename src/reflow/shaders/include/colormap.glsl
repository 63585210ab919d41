// Colour maps, each sampled at COLORMAP_SAMPLES_EACH points and linearly interpolated: twin
// of colormap in reflow/render/colormap.py, which defines COLORMAP_SAMPLES (every map's
// samples, one map after another, in the order of its COLORMAPS).
const vec3 SAMPLES[] = COLORMAP_SAMPLES;

vec3 colormap(int map, float t) {
    float x = clamp(t, 0.0, 1.0) * float(COLORMAP_SAMPLES_EACH - 1);
    int i = min(int(x), COLORMAP_SAMPLES_EACH - 2);
    int first = COLORMAP_SAMPLES_EACH * map;
    return mix(SAMPLES[first + i], SAMPLES[first + i + 1], x - float(i));
}
