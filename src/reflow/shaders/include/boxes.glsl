// Reintegration's box distribution: twin of box_overlap in reflow/sim/reference.py.

// Share of the box [centre - r, centre + r] that falls in the cell [k - 0.5, k + 0.5],
// along one axis, both relative to the source cell's centre. Returns (fraction of the
// box's mass, middle of the overlap relative to cell k's centre).
// Since 2r < 1 the box has at most two pieces: the one in cell k and the one beyond a face
// of it. The smaller piece's share is divided out and the larger one takes exactly the rest,
// so the fractions of all receivers sum to 1 to one rounding, whatever r (two shares divided
// out separately would not, and their roundings drift the total mass); and a mirrored box
// (centre -> -centre, k -> -k) gets exactly the mirrored shares, since its pieces are the same
// two lengths swapped. Selects, not branches: the gather is bound by this arithmetic.
vec2 box_overlap(float centre, float k, float r) {
    float a = centre - r;
    float b = centre + r;
    float lo = max(a, k - 0.5);
    float hi = min(b, k + 0.5);
    float inside = hi - lo;  // the piece in cell k (<= 0: none)
    float outside = max(max((k - 0.5) - a, b - (k + 0.5)), 0.0);  // the piece beyond its faces
    float smaller = min(inside, outside) / (b - a);
    float share = inside < outside ? smaller : (outside < inside ? 1.0 - smaller : 0.5);
    return inside > 0.0 ? vec2(share, 0.5 * (lo + hi) - k) : vec2(0.0);
}
