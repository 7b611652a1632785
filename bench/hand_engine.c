/*
 * The engine of models/engine.pog written by hand, as a C programmer would
 * without pogc: the equations (9)-(10) with loops over the cylinders and a
 * fixed-step RK4.  The baseline for bench/simulators.py.
 *
 *   cc -O2 -std=c99 -o hand_engine hand_engine.c -lm && ./hand_engine 1.0 1e-5
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define NCYL 4
#define PI 3.14159265358979323846
#define NZ (3 * NCYL + 6)

static const double R_f = 140, R_t = 140, L_1 = 0.1, C_i = 2.5e-3, L_i = 0.01, R_i = 1, C_c = 4.5e-4,
                    L_e = 0.01, R_e = 0.013, C_e = 1.2, L_2 = 0.01, R_m = 9.9, J_m = 1.2987, A = 0.0161,
                    l_1 = 0.042, l_2 = 0.129, P_a = 0, tau_e = 0, omega_0 = 157;

static double phi(double a)
{
    double s = sin(a);
    return l_1 * s * (1 + l_1 * cos(a) / sqrt(l_2 * l_2 - l_1 * l_1 * s * s));
}

/* z = [Q_in, P_i, Q_i[n], P_c[n], Q_e[n], P_e, Q_out, omega_m, theta] */
static void rhs(const double *z, double *dz)
{
    const double *Q_i = z + 2, *P_c = z + 2 + NCYL, *Q_e = z + 2 + 2 * NCYL;
    double Q_in = z[0], P_i = z[1], P_e = z[2 + 3 * NCYL], Q_out = z[3 + 3 * NCYL];
    double w = z[4 + 3 * NCYL], theta = z[5 + 3 * NCYL];
    double sum_i = 0, sum_e = 0, torque = 0;
    int k;
    for (k = 0; k < NCYL; ++k) {
        double f = phi(theta + 4 * PI * k / NCYL);
        sum_i += Q_i[k];
        sum_e += Q_e[k];
        torque += A * f * P_c[k];
        dz[2 + k] = (P_i - R_i * Q_i[k] - P_c[k]) / L_i;
        dz[2 + NCYL + k] = (Q_i[k] - Q_e[k] - A * f * w) / C_c;
        dz[2 + 2 * NCYL + k] = (P_c[k] - R_e * Q_e[k] - P_e) / L_e;
    }
    dz[0] = (P_a - (R_f + R_t) * Q_in - P_i) / L_1;
    dz[1] = (Q_in - sum_i) / C_i;
    dz[2 + 3 * NCYL] = (sum_e - Q_out) / C_e;
    dz[3 + 3 * NCYL] = (P_e - R_m * Q_out - P_a) / L_2;
    dz[4 + 3 * NCYL] = (torque - tau_e) / J_m;
    dz[5 + 3 * NCYL] = w;
}

int main(int argc, char **argv)
{
    double t_end = argc > 1 ? atof(argv[1]) : 1.0, h = argc > 2 ? atof(argv[2]) : 1e-5;
    double z[NZ] = {0}, k1[NZ], k2[NZ], k3[NZ], k4[NZ], w[NZ];
    long steps = lround(t_end / h), s;
    int i;
    z[1] = P_a;
    for (i = 0; i < NCYL; ++i) {
        z[2 + NCYL + i] = P_a;
    }
    z[2 + 3 * NCYL] = P_a;
    z[4 + 3 * NCYL] = omega_0;
    for (s = 0; s < steps; ++s) {
        rhs(z, k1);
        for (i = 0; i < NZ; ++i) w[i] = z[i] + h / 2 * k1[i];
        rhs(w, k2);
        for (i = 0; i < NZ; ++i) w[i] = z[i] + h / 2 * k2[i];
        rhs(w, k3);
        for (i = 0; i < NZ; ++i) w[i] = z[i] + h * k3[i];
        rhs(w, k4);
        for (i = 0; i < NZ; ++i) z[i] = z[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    for (i = 0; i < NZ; ++i) printf("%s%.17g", i ? "," : "", z[i]);
    printf("\n");
    return 0;
}
