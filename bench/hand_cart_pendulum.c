/* Hand-written IBISMC law of the cart-pendulum (examples/cart_pendulum.yaml), for bench/bench_codegen.py.
 *
 * Written from the design equations by hand (not generated), the way a control engineer would:
 * regular form x = (x + 4l/3 atanh(sin th), dx + 4l dth/(3 cos th), th, dth), H1 = tan(x3)(g + c x4^2/cos x3)
 * with c = 4l/3, H10 = 0, H11 = g, H12 = tan, then the backstepping chain of design.py:
 *   e1 = x1 - r0, x2* = r1 - k1 e1 - h1 chi1, e2 = x2 - x2*, v = x2*' - e1 - k2 e2 - h2 chi2,
 *   e3 = tan x3 - v/g, x4* = cos^2 x3 (v'/g - g e2 - k3 e3 - h3 chi3), e4 = x4 - x4*, sigma = e4 + z,
 *   e4' = a + b U, U = (-h4 e4 - a - k4 (sigma + k5 sign sigma)) / b, u = U - m l x4^2 sin x3.
 */
#include <math.h>
#include "hand_cart_pendulum.h"

double hand_cart_pendulum_u(const hand_params *p, const double q[4], const double chi[3], double z,
                            const double r[5], double *U_out, double *sigma_out)
{
    const double k1 = p->kappa[0], k2 = p->kappa[1], k3 = p->kappa[2], k4 = p->kappa[3], k5 = p->kappa[4];
    const double h1 = p->eta[0], h2 = p->eta[1], h3 = p->eta[2], h4 = p->eta[3];
    const double g = p->g, l = p->l, c = 4.0 * l / 3.0;
    const double s = sin(q[2]), co = cos(q[2]), ta = s / co, sec2 = 1.0 / (co * co);
    /* regular form */
    const double x1 = q[0] + c * atanh(s), x2 = q[1] + c * q[3] / co, x4 = q[3];
    const double H1 = ta * (g + c * x4 * x4 / co);
    const double dH1_dx3 = g * sec2 + c * x4 * x4 * (co * co + 2.0 * s * s) / (co * co * co);
    const double dH1_dx4 = 2.0 * c * x4 * s / (co * co);
    const double den = l * (4.0 * p->M + 3.0 * p->m * s * s + p->m);
    const double H2 = 3.0 * g * (p->M + p->m) * s / den, G2 = -3.0 * co / den;
    /* backstepping chain */
    const double e1 = x1 - r[0];
    const double x2s = r[1] - k1 * e1 - h1 * chi[0];
    const double e2 = x2 - x2s;
    const double x2s_d = r[2] - k1 * (x2 - r[1]) - h1 * e1;
    const double e2_d = H1 - x2s_d;
    const double v = x2s_d - e1 - k2 * e2 - h2 * chi[1];
    const double v_d = r[3] - k1 * (H1 - r[2]) - h1 * (x2 - r[1]) - (x2 - r[1]) - k2 * e2_d - h2 * e2;
    const double e3 = ta - v / g;
    const double N = v_d / g - g * e2 - k3 * e3 - h3 * chi[2];
    const double e4 = x4 - co * co * N;
    const double sigma = e4 + z;
    /* N' = A0 + A1 x4' */
    const double x2s_dd = r[3] - k1 * (H1 - r[2]) - h1 * (x2 - r[1]);
    const double e3_d = sec2 * x4 - v_d / g;
    const double A0 = (r[4] + k1 * r[3] - (k1 + k2) * dH1_dx3 * x4 - (h1 + 1.0) * (H1 - r[2]) + k2 * x2s_dd
                       - h2 * e2_d) / g - g * e2_d - k3 * e3_d - h3 * e3;
    const double A1 = -(k1 + k2) * dH1_dx4 / g;
    const double one_minus = 1.0 - co * co * A1;
    const double a = H2 * one_minus + 2.0 * co * s * x4 * N - co * co * A0;
    const double b = G2 * one_minus;
    const double sgn = (double)((sigma > 0) - (sigma < 0));
    const double U = (-h4 * e4 - a - k4 * (sigma + k5 * sgn)) / b;
    *U_out = U;
    *sigma_out = sigma;
    return U - p->m * l * x4 * x4 * s;
}
