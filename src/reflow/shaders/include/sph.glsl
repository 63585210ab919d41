// SPH kernels and pair terms: twins of the functions of the same names in
// reflow/sim/reference.py.

const float PI = 3.14159265358979;

// The Wendland C2 kernel's normalisation with support h: 7/(pi h^2) in 2D, 21/(2 pi h^3) in 3D.
float kernel_norm(float h) {
#if DIMENSIONS == 3
    return 21.0 / (2.0 * PI * h * h * h);
#else
    return 7.0 / (PI * h * h);
#endif
}

// Wendland C2 kernel with support h: kernel_norm(h) (1-q)^4 (1+4q).
float kernel_w(float dist, float h) {
    float q = min(dist / h, 1.0);
    float t = 1.0 - q;
    return kernel_norm(h) * (t * t) * (t * t) * (1.0 + 4.0 * q);
}

// dW/dr of kernel_w (<= 0).
float kernel_dw(float dist, float h) {
    float q = min(dist / h, 1.0);
    float t = 1.0 - q;
    return kernel_norm(h) * (-20.0 * q * t * t * t) / h;
}

uniform float rest_density;
uniform float stiffness;
uniform float exponent;
uniform float max_pressure;  // reference.max_pressure: p / rho^2 and its stencil sums stay in float32

// ratio^exponent. A whole exponent (Tait's usual 1 and 7) by multiplication: exact for 1 and within
// a few roundings for 7, where pow's exp2(exponent * log2(ratio)) is not (llvmpipe's: up to 2.6e-7
// of the ratio for 1, beyond 2e-6 for 7; tests/sim/test_sph.py).
float tait_power(float ratio) {
    if (exponent != floor(exponent)) return pow(ratio, exponent);
    float power = ratio;
    for (int i = 1; i < int(exponent); i++) power *= ratio;
    return power;
}

// Tait k((rho/rho0)^lambda - 1) or Moroz k rho (rho/rho0 - 1); never below 0 when
// CLIP_NEGATIVE_PRESSURE, so that a free surface's density deficit gives no tension.
float equation_of_state(float rho) {
    float ratio = min(rho / rest_density, MAX_DENSITY_RATIO);
#if EQUATION_OF_STATE_TAIT
    float pressure = stiffness * (tait_power(ratio) - 1.0);
#else
    float pressure = stiffness * rho * (ratio - 1.0);
#endif
    pressure = min(pressure, max_pressure);
#if CLIP_NEGATIVE_PRESSURE
    pressure = max(pressure, 0.0);
#endif
    return pressure;
}

// A cell's own factors in the pair terms, once a cell: p/rho^2 and 1/rho, rho floored at
// DENSITY_FLOOR rest densities. From rho = SQRT_FLOAT_MAX on, rho^2 overflows float32 and p is
// divided by rho twice instead.
const float SQRT_FLOAT_MAX = 1.8e19;
vec2 pair_factors(float rho) {
    float rho_floored = max(rho, DENSITY_FLOOR * rest_density);
    float p = equation_of_state(rho);
    float p_over_rho2 = rho_floored < SQRT_FLOAT_MAX ? p / (rho_floored * rho_floored) : p / rho_floored / rho_floored;
    return vec2(p_over_rho2, 1.0 / rho_floored);
}

// Symmetric pressure acceleration of one pair: -m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W.
vecD pressure_term(float p_over_rho2_i, float p_over_rho2_j, float m_j, vecD grad) {
    return -(m_j * (p_over_rho2_i + p_over_rho2_j)) * grad;
}

// Morris's viscosity of one pair: nu m_j (1/rho_i + 1/rho_j) (x.gradW)/(r^2+eta^2) v_ij.
vecD viscosity_term(float nu, float inv_rho_i, float inv_rho_j, float m_j, vecD x_ij, vecD grad, vecD v_ij, float h) {
    float weight = nu * m_j * (inv_rho_i + inv_rho_j) * dot(x_ij, grad)
                 / (dot(x_ij, x_ij) + VISCOSITY_SOFTENING * h * h);
    return weight * v_ij;
}

// The mouse brush: relaxes the velocity towards the drag's at `strength` per unit time,
// with a smooth (1 - q^2)^2 falloff over `radius`. `from_centre` is the particle's
// displacement from the brush's centre.
vecD brush_force(vecD from_centre, vecD velocity, float radius, float strength, vecD brush_velocity) {
    if (strength <= 0.0) return vecD(0.0);
    float q2 = dot(from_centre, from_centre) / (radius * radius);
    if (q2 >= 1.0) return vecD(0.0);
    float w = (1.0 - q2) * (1.0 - q2);
    return strength * w * (brush_velocity - velocity);
}
