/* The hand-written cart-pendulum law of bench/hand_cart_pendulum.c (the baseline of bench/bench_codegen.py). */
#ifndef HAND_CART_PENDULUM_H
#define HAND_CART_PENDULUM_H

typedef struct {
    double m, M, l, g;
    double kappa[5];
    double eta[4];
} hand_params;

double hand_cart_pendulum_u(const hand_params *p, const double q[4], const double chi[3], double z,
                            const double r[5], double *U_out, double *sigma_out);

#endif
