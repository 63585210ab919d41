// Reintegration's box distribution: twin of box_overlap in reflow/sim/reference.py.

// Share of the box [centre - r, centre + r] that falls in the cell [k - 0.5, k + 0.5],
// along one axis, both relative to the source cell's centre. Returns (fraction of the
// box's mass, middle of the overlap relative to cell k's centre).
// Since 2r < 1 the box spans at most two cells, split at `edge`: the lower one takes
// t and the upper one exactly 1 - t, so the fractions of all receivers sum to 1 to
// one rounding, whatever r and however the division rounds.
vec2 box_overlap(float centre, float k, float r) {
    float a = centre - r;
    float b = centre + r;
    float lower = floor(a + 0.5);
    float edge = lower + 0.5;
    float t = clamp((edge - a) / (b - a), 0.0, 1.0);
    if (k == lower) return vec2(t, 0.5 * (a + min(b, edge)) - k);
    if (k == lower + 1.0) return vec2(1.0 - t, 0.5 * (edge + b) - k);
    return vec2(0.0);
}
