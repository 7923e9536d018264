/* The matrix exponential shared by the vehicle models (fmu/vehicle, fmu/bogie): their
 * exact hold over a communication step is expm of the augmented system matrix
 * (model/vehicle.py's hold_propagator, scipy.linalg.expm there). Static functions in a
 * header: each model compiles its own copy of this one source. */
#ifndef WHEELRAIL_EXPM_H
#define WHEELRAIL_EXPM_H

#include <math.h>
#include <string.h>

#define EXPM_MAX 11 /* the largest augmented system: the bogie's 8 states + 3 inputs */


static void matmul(int n, const double *a, const double *b, double *c) {
    double t[EXPM_MAX * EXPM_MAX];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int l = 0; l < n; l++) s += a[i * n + l] * b[l * n + j];
            t[i * n + j] = s;
        }
    memcpy(c, t, sizeof(double) * (size_t)(n * n));
}

/* Solve d x = b for x (n x n, partial pivoting), b overwritten by x; d destroyed. */
static void solve(int n, double *d, double *b) {
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int r = col + 1; r < n; r++)
            if (fabs(d[r * n + col]) > fabs(d[piv * n + col])) piv = r;
        if (piv != col)
            for (int j = 0; j < n; j++) {
                double t = d[col * n + j];
                d[col * n + j] = d[piv * n + j];
                d[piv * n + j] = t;
                t = b[col * n + j];
                b[col * n + j] = b[piv * n + j];
                b[piv * n + j] = t;
            }
        for (int r = col + 1; r < n; r++) {
            double f = d[r * n + col] / d[col * n + col];
            for (int j = col; j < n; j++) d[r * n + j] -= f * d[col * n + j];
            for (int j = 0; j < n; j++) b[r * n + j] -= f * b[col * n + j];
        }
    }
    for (int col = n - 1; col >= 0; col--)
        for (int j = 0; j < n; j++) {
            double s = b[col * n + j];
            for (int l = col + 1; l < n; l++) s -= d[col * n + l] * b[l * n + j];
            b[col * n + j] = s / d[col * n + col];
        }
}

/* expm(a) by the [6/6] Pade approximant of a / 2^s (infinity norm <= 0.5), squared s times. */
static void expm(int n, const double *a, double *e) {
    double norm = 0.0;
    for (int i = 0; i < n; i++) {
        double row = 0.0;
        for (int j = 0; j < n; j++) row += fabs(a[i * n + j]);
        if (row > norm) norm = row;
    }
    int s = 0;
    if (norm > 0.5) s = (int)ceil(log2(norm / 0.5));
    double scale = ldexp(1.0, -s);
    double x[EXPM_MAX * EXPM_MAX], p[EXPM_MAX * EXPM_MAX], num[EXPM_MAX * EXPM_MAX], den[EXPM_MAX * EXPM_MAX];
    for (int i = 0; i < n * n; i++) x[i] = a[i] * scale;
    double c = 1.0;
    for (int i = 0; i < n * n; i++) num[i] = den[i] = 0.0;
    for (int i = 0; i < n; i++) num[i * n + i] = den[i * n + i] = 1.0;
    memcpy(p, x, sizeof(double) * (size_t)(n * n));
    for (int j = 1; j <= 6; j++) {
        c *= (double)(6 - j + 1) / (double)(j * (12 - j + 1));
        double sign = (j % 2) ? -1.0 : 1.0;
        for (int i = 0; i < n * n; i++) {
            num[i] += c * p[i];
            den[i] += sign * c * p[i];
        }
        if (j < 6) matmul(n, p, x, p);
    }
    solve(n, den, num);
    for (int i = 0; i < s; i++) matmul(n, num, num, num);
    memcpy(e, num, sizeof(double) * (size_t)(n * n));
}

#endif /* WHEELRAIL_EXPM_H */
