// Reintegration's box distribution: twin of box_overlap in reflow/sim/reference.py.

// Share of the box [centre - r, centre + r] that falls in the cell [k - 0.5, k + 0.5],
// along one axis, both relative to the source cell's centre. Returns (fraction of the
// box's mass, middle of the overlap relative to cell k's centre).
// Since 2r < 1 the box spans at most two cells, split at `edge`. The smaller piece's share
// is divided out and the larger one takes exactly the rest, so the fractions of all receivers
// sum to 1 to one rounding, whatever r (two shares divided out separately would not, and
// their roundings drift the total mass); and a mirrored box (centre -> -centre, k -> -k)
// gets exactly the mirrored shares, since its pieces are the same two lengths swapped.
vec2 box_overlap(float centre, float k, float r) {
    float a = centre - r;
    float b = centre + r;
    float lower = floor(a + 0.5);
    float edge = lower + 0.5;
    float below = edge - a;  // the length in the lower cell, if the box spans two
    float above = b - edge;  // the length in the upper cell (<= 0: the box lies in the lower one)
    float smaller = max(min(below, above), 0.0) / (b - a);  // the smaller piece's share
    if (k == lower) {
        float share = below < above ? smaller : (above < below ? 1.0 - smaller : 0.5);
        return vec2(share, 0.5 * (a + min(b, edge)) - k);
    }
    if (k == lower + 1.0) {
        float share = above < below ? smaller : (below < above ? 1.0 - smaller : 0.5);
        return vec2(share, 0.5 * (edge + b) - k);
    }
    return vec2(0.0);
}
