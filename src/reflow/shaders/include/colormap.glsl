// The "inferno" colour map (matplotlib's, sampled at 9 points), linearly interpolated.
const vec3 INFERNO[9] = vec3[9](
    vec3(0.001, 0.000, 0.014), vec3(0.122, 0.047, 0.282), vec3(0.333, 0.059, 0.427),
    vec3(0.533, 0.133, 0.416), vec3(0.729, 0.212, 0.333), vec3(0.890, 0.349, 0.200),
    vec3(0.976, 0.549, 0.039), vec3(0.976, 0.788, 0.196), vec3(0.988, 1.000, 0.643));

vec3 colormap(float t) {
    float x = clamp(t, 0.0, 1.0) * 8.0;
    int i = min(int(x), 7);
    return mix(INFERNO[i], INFERNO[i + 1], x - float(i));
}
