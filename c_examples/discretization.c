/*
 * Benchmark 1 of mrisph (docs/method.md, "Benchmark 1"): discretisation errors of dG/dx and lap G on a
 * two-resolution band layout, for {zeroth, high} order x {fixed, variable} MR modes.
 *
 *   G(x, y) = -(x^3 + y^3) + exp(-((x-b)/a)^2 - ((y-b)/a)^2)
 *
 * Layout: the unit square, coarse particles (d = 0.01) for y < 0.25 and y >= 0.75, fine ones
 * (d = 0.005) for 0.25 <= y < 0.75, each on its own lattice-cell centres, padded by 3 h_large
 * outside the square with the same layout. Errors over the particles inside the square:
 * relative L2 sqrt(sum V e^2 / sum V exact^2) and max|e| / max|exact|, for the whole square and
 * the interface bands |y - 0.25| < 2 h_large, |y - 0.75| < 2 h_large.
 *
 * Usage: discretization [options] OUTDIR
 *   -a A            Gaussian width a (default 0.1)
 *   -b B            Gaussian centre b (default 0.5)
 *   --scale S       resolution scale: d = 0.01/S and 0.005/S (default 1)
 *   --threads N     worker threads (default 0: every core)
 *   --max-error E   one bound for every high-order case (see below)
 *
 * Writes OUTDIR/<order>_<mode>_<dGdx|lapG>.csv (x, y, spacing, numerical, exact) for the
 * particles inside the square, OUTDIR/error_<dGdx|lapG>_<order>.png (numerical minus exact,
 * fixed and variable mode side by side on one symmetric colour scale), and prints the error
 * table.
 *
 * Exit status: 0 when every checked figure is within its bound, 1 when one is not, 2 on a usage,
 * library or output (CSV or PNG write) error. On the default case (a = 0.1, b = 0.5, scale 1,
 * no --max-error) every figure of the table, zeroth and high order, L2 and max, over the square
 * and over the interface bands (32 in all), is checked against its target, the README's table
 * (which this driver printed), within 1 %: the operators are bitwise the same whatever the
 * threads, so the margin only covers the C library's exp and the sums' rounding. Otherwise
 * only the high-order relative L2 errors over the square are bounded: by 1.5 times the errors an
 * independent numpy implementation gives on the default case (fixed 1.37e-2 for dG/dx and
 * 1.8e-2 for lap G, variable 3.45e-3 and 4.8e-3), shrunk by 4 per doubling of the scale
 * (second-order convergence); with other a or b, give --max-error.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "mrisph.h"

typedef struct {
    double a, b;
} Gauss;

static double g_exp(const Gauss *g, double x, double y) {
    double u = (x - g->b) / g->a, v = (y - g->b) / g->a;
    return exp(-u * u - v * v);
}
static double g_value(const Gauss *g, double x, double y) {
    return -(x * x * x + y * y * y) + g_exp(g, x, y);
}
static double g_dx(const Gauss *g, double x, double y) {
    return -3.0 * x * x - 2.0 * (x - g->b) / (g->a * g->a) * g_exp(g, x, y);
}
static double g_lap(const Gauss *g, double x, double y) {
    double a2 = g->a * g->a;
    double r2 = (x - g->b) * (x - g->b) + (y - g->b) * (y - g->b);
    return -6.0 * (x + y) + (4.0 * r2 / (a2 * a2) - 4.0 / a2) * g_exp(g, x, y);
}

/* Lattice-cell centres (i + 1/2) d lying in [lo, hi). */
static size_t centres(double d, double lo, double hi, double *out) {
    long first = (long)ceil(lo / d - 0.5 - 1e-9);
    long last = (long)ceil(hi / d - 0.5 - 1e-9) - 1;
    size_t n = 0;
    for (long i = first; i <= last; ++i) {
        if (out) out[n] = ((double)i + 0.5) * d;
        ++n;
    }
    return n;
}

static int fine_band(double y) { return y >= 0.25 && y < 0.75; }

/* Builds the padded band layout; returns the particle count (positions 2n, spacing n). */
static size_t band_layout(double d_large, double d_small, double pad, double **pos, double **spacing) {
    size_t cap = 0;
    double ds[2] = {d_large, d_small};
    for (int k = 0; k < 2; ++k) {
        size_t m = centres(ds[k], -pad, 1.0 + pad, NULL);
        cap += m * m;
    }
    *pos = malloc(2 * cap * sizeof(double));
    *spacing = malloc(cap * sizeof(double));
    if (!*pos || !*spacing) {
        fprintf(stderr, "out of memory\n");
        exit(2);
    }
    size_t n = 0;
    for (int k = 0; k < 2; ++k) {
        size_t m = centres(ds[k], -pad, 1.0 + pad, NULL);
        double *c = malloc(m * sizeof(double));
        if (!c) exit(2);
        centres(ds[k], -pad, 1.0 + pad, c);
        for (size_t j = 0; j < m; ++j) {
            if (fine_band(c[j]) != (k == 1)) continue;
            for (size_t i = 0; i < m; ++i) {
                (*pos)[2 * n] = c[i];
                (*pos)[2 * n + 1] = c[j];
                (*spacing)[n] = ds[k];
                ++n;
            }
        }
        free(c);
    }
    return n;
}

typedef struct {
    double l2, max;
} Errors;

/* Relative errors over the particles selected by `band` (0: whole square, 1: interface bands). */
static Errors errors(size_t n, const double *pos, const double *d, const double *num,
                     const double *exact, int band, double band_half_width) {
    double se = 0, sx = 0, emax = 0, xmax = 0;
    for (size_t i = 0; i < n; ++i) {
        double x = pos[2 * i], y = pos[2 * i + 1];
        if (x < 0 || x > 1 || y < 0 || y > 1) continue;
        if (band && !(fabs(y - 0.25) < band_half_width || fabs(y - 0.75) < band_half_width)) continue;
        double v = d[i] * d[i], e = num[i] - exact[i];
        se += v * e * e;
        sx += v * exact[i] * exact[i];
        if (fabs(e) > emax) emax = fabs(e);
        if (fabs(exact[i]) > xmax) xmax = fabs(exact[i]);
    }
    Errors r = {sqrt(se / sx), emax / xmax};
    return r;
}

static int write_csv(const char *dir, const char *name, size_t n, const double *pos,
                     const double *d, const double *num, const double *exact) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s.csv", dir, name);
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    fprintf(f, "x,y,spacing,numerical,exact\n");
    for (size_t i = 0; i < n; ++i) {
        double x = pos[2 * i], y = pos[2 * i + 1];
        if (x < 0 || x > 1 || y < 0 || y > 1) continue;
        fprintf(f, "%.17g,%.17g,%.17g,%.17g,%.17g\n", x, y, d[i], num[i], exact[i]);
    }
    int failed = ferror(f);
    if (fclose(f) != 0 || failed) {
        fprintf(stderr, "cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

/* The README's table for the default case: [order][mode][field] = {L2 square, max square, L2
 * band, max band}, order zeroth/high, mode fixed/variable, field dG/dx / lap G. */
static const double TARGETS[2][2][2][4] = {
    {{{1.497e-02, 1.365e-02, 1.594e-02, 2.590e-02}, {3.157e-02, 2.761e-02, 5.591e-01, 1.053e+00}},
     {{2.819e-02, 2.917e-02, 4.171e-02, 7.614e-02}, {1.575e-01, 1.404e-01, 2.858e+00, 5.356e+00}}},
    {{{9.079e-03, 1.608e-02, 3.812e-04, 7.476e-04}, {1.209e-02, 1.394e-02, 6.652e-03, 1.584e-02}},
     {{2.257e-03, 4.001e-03, 1.613e-04, 2.016e-04}, {3.211e-03, 3.681e-03, 6.957e-03, 2.794e-02}}}};

/* The relative tolerance of the figures against their targets. */
#define TARGET_TOLERANCE 0.01

static void usage(const char *prog) {
    fprintf(stderr,
            "usage: %s [-a A] [-b B] [--scale S] [--threads N] [--max-error E] OUTDIR\n", prog);
}

#define CHECK(call)                                                                  \
    do {                                                                             \
        int status_ = (call);                                                        \
        if (status_ != MRISPH_OK) {                                                  \
            fprintf(stderr, "%s failed: %s (%s)\n", #call, mrisph_last_error_message(), \
                    mrisph_status_name(status_));                                    \
            return 2;                                                                \
        }                                                                            \
    } while (0)

int main(int argc, char **argv) {
    Gauss g = {0.1, 0.5};
    double scale = 1.0, max_error = -1.0;
    long threads = 0;
    const char *outdir = NULL;
    for (int i = 1; i < argc; ++i) {
        const char *arg = argv[i];
        int has_value = i + 1 < argc;
        if (!strcmp(arg, "-a") && has_value) g.a = atof(argv[++i]);
        else if (!strcmp(arg, "-b") && has_value) g.b = atof(argv[++i]);
        else if (!strcmp(arg, "--scale") && has_value) scale = atof(argv[++i]);
        else if (!strcmp(arg, "--threads") && has_value) threads = atol(argv[++i]);
        else if (!strcmp(arg, "--max-error") && has_value) max_error = atof(argv[++i]);
        else if (!strcmp(arg, "-h") || !strcmp(arg, "--help")) {
            usage(argv[0]);
            return 0;
        } else if (arg[0] != '-' && !outdir) outdir = arg;
        else {
            usage(argv[0]);
            return 2;
        }
    }
    if (!outdir || !(g.a > 0) || !(scale > 0) || threads < 0) {
        usage(argv[0]);
        return 2;
    }
    if (mkdir(outdir, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "cannot create %s: %s\n", outdir, strerror(errno));
        return 2;
    }

    const double k = 1.3, d_large = 0.01 / scale, d_small = 0.005 / scale;
    const double h_large = k * d_large;
    double *pos, *d;
    size_t n = band_layout(d_large, d_small, 3.0 * h_large, &pos, &d);

    MrisphParticles *p = NULL;
    CHECK(mrisph_particles_create(&p));
    CHECK(mrisph_particles_add(p, n, pos, d));
    CHECK(mrisph_particles_set_smoothing_ratio(p, k));
    CHECK(mrisph_particles_set_threads(p, (size_t)threads));

    double *phi = malloc(n * sizeof(double)), *grad = malloc(2 * n * sizeof(double));
    double *num = malloc(n * sizeof(double)), *exact_dx = malloc(n * sizeof(double));
    double *exact_lap = malloc(n * sizeof(double));
    if (!phi || !grad || !num || !exact_dx || !exact_lap) return 2;
    for (size_t i = 0; i < n; ++i) {
        double x = pos[2 * i], y = pos[2 * i + 1];
        phi[i] = g_value(&g, x, y);
        exact_dx[i] = g_dx(&g, x, y);
        exact_lap[i] = g_lap(&g, x, y);
    }

    /* Bounds for the high-order L2 errors over the square (see the header comment). */
    const double s2 = scale * scale;
    const int default_case = g.a == 0.1 && g.b == 0.5 && scale == 1.0 && !(max_error > 0);
    const double bound[2][2] = {{1.37e-2 / s2, 1.8e-2 / s2}, {3.45e-3 / s2, 4.8e-3 / s2}};

    printf("Discretisation benchmark: %zu particles (d = %g / %g, k = %g), a = %g, b = %g\n", n,
           d_large, d_small, k, g.a, g.b);
    printf("relative errors over the unit square and over the interface bands |y - 0.25|, "
           "|y - 0.75| < 2 h_large\n\n");
    printf("%-8s %-9s %-6s | %10s %10s | %10s %10s | %10s\n", "order", "mode", "field", "L2 square",
           "max square", "L2 band", "max band", "bound");
    printf("---------------------------+-----------------------+-----------------------+-----------\n");
    /* The particles inside the square, for the maps; errors kept per case. */
    size_t n_in = 0;
    for (size_t i = 0; i < n; ++i)
        n_in += pos[2 * i] >= 0 && pos[2 * i] <= 1 && pos[2 * i + 1] >= 0 && pos[2 * i + 1] <= 1;
    double *pos_in = malloc(2 * n_in * sizeof(double)), *d_in = malloc(n_in * sizeof(double));
    double *err_in[2][2][2]; /* [order][mode][field] */
    if (!pos_in || !d_in) return 2;
    for (size_t i = 0, k = 0; i < n; ++i) {
        if (!(pos[2 * i] >= 0 && pos[2 * i] <= 1 && pos[2 * i + 1] >= 0 && pos[2 * i + 1] <= 1)) continue;
        pos_in[2 * k] = pos[2 * i], pos_in[2 * k + 1] = pos[2 * i + 1], d_in[k++] = d[i];
    }
    int failures = 0;
    const int orders[2] = {MRISPH_OPERATOR_ZEROTH_ORDER, MRISPH_OPERATOR_HIGH_ORDER};
    const char *order_names[2] = {"zeroth", "high"};
    const int modes[2] = {MRISPH_MR_FIXED, MRISPH_MR_VARIABLE};
    const char *mode_names[2] = {"fixed", "variable"};
    for (int o = 0; o < 2; ++o) {
        for (int m = 0; m < 2; ++m) {
            CHECK(mrisph_gradient(p, modes[m], orders[o], phi, n, grad, 2 * n));
            for (int field = 0; field < 2; ++field) {
                const double *exact = field == 0 ? exact_dx : exact_lap;
                if (field == 0) {
                    for (size_t i = 0; i < n; ++i) num[i] = grad[2 * i];
                } else {
                    CHECK(mrisph_laplacian(p, modes[m], orders[o], phi, n, num, n));
                }
                const char *field_name = field == 0 ? "dGdx" : "lapG";
                Errors all = errors(n, pos, d, num, exact, 0, 2.0 * h_large);
                Errors band = errors(n, pos, d, num, exact, 1, 2.0 * h_large);
                char bound_text[32] = "-";
                if (default_case) {
                    const double *target = TARGETS[o][m][field];
                    const double got[4] = {all.l2, all.max, band.l2, band.max};
                    const char *figure[4] = {"L2 square", "max square", "L2 band", "max band"};
                    int ok = 1;
                    for (int q = 0; q < 4; ++q) {
                        if (!(fabs(got[q] / target[q] - 1.0) <= TARGET_TOLERANCE)) {
                            fprintf(stderr, "%s %s %s %s: %.4e, target %.4e (+-%g %%)\n",
                                    order_names[o], mode_names[m], field == 0 ? "dG/dx" : "lap G",
                                    figure[q], got[q], target[q], 100.0 * TARGET_TOLERANCE);
                            ok = 0;
                        }
                    }
                    snprintf(bound_text, sizeof bound_text, "table %s", ok ? "ok" : "EXCEEDED");
                    failures += !ok;
                } else if (orders[o] == MRISPH_OPERATOR_HIGH_ORDER) {
                    double b = max_error > 0 ? max_error : bound[m][field];
                    int ok = all.l2 <= b;
                    snprintf(bound_text, sizeof bound_text, "%.2e %s", b, ok ? "ok" : "EXCEEDED");
                    failures += !ok;
                }
                printf("%-8s %-9s %-6s | %10.3e %10.3e | %10.3e %10.3e | %s\n", order_names[o],
                       mode_names[m], field_name, all.l2, all.max, band.l2, band.max, bound_text);
                char name[64];
                snprintf(name, sizeof name, "%s_%s_%s", order_names[o], mode_names[m], field_name);
                if (write_csv(outdir, name, n, pos, d, num, exact) != 0) return 2;
                double *e = err_in[o][m][field] = malloc(n_in * sizeof(double));
                if (!e) return 2;
                for (size_t i = 0, k = 0; i < n; ++i) {
                    double x = pos[2 * i], y = pos[2 * i + 1];
                    if (x >= 0 && x <= 1 && y >= 0 && y <= 1) e[k++] = num[i] - exact[i];
                }
            }
        }
    }
    /* Error maps: per field and order, fixed and variable side by side on one scale. */
    const char *field_names[2] = {"dGdx", "lapG"};
    for (int o = 0; o < 2; ++o) {
        for (int field = 0; field < 2; ++field) {
            double emax = 0;
            for (int m = 0; m < 2; ++m)
                for (size_t k = 0; k < n_in; ++k)
                    if (fabs(err_in[o][m][field][k]) > emax) emax = fabs(err_in[o][m][field][k]);
            if (!(emax > 0)) emax = 1e-300;
            char titles[2][64], path[4096], label[64];
            MrisphPanel panels[2];
            for (int m = 0; m < 2; ++m) {
                snprintf(titles[m], sizeof titles[m], "%s order, %s", order_names[o], mode_names[m]);
                MrisphPanel panel = {titles[m], n_in, pos_in, d_in, err_in[o][m][field]};
                panels[m] = panel;
            }
            snprintf(path, sizeof path, "%s/error_%s_%s.png", outdir, field_names[field], order_names[o]);
            snprintf(label, sizeof label, "%s error", field_names[field]);
            CHECK(mrisph_write_png(path, 2, panels, MRISPH_COLOUR_MAP_DIVERGING, -emax, emax, label, 400));
            for (int m = 0; m < 2; ++m) free(err_in[o][m][field]);
        }
    }
    free(pos_in);
    free(d_in);

    size_t first = 0, zeroth = 0;
    CHECK(mrisph_stencil_fallbacks(p, MRISPH_MR_VARIABLE, &first, &zeroth));
    printf("\nhigh-order stencil fallbacks (variable mode): %zu first order, %zu zeroth order\n",
           first, zeroth);
    printf("CSV files and PNG error maps written to %s\n", outdir);

    mrisph_particles_destroy(p);
    free(pos);
    free(d);
    free(phi);
    free(grad);
    free(num);
    free(exact_dx);
    free(exact_lap);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "cannot write the table to the standard output\n");
        return 2;
    }
    if (failures) {
        fprintf(stderr, "%d case(s) with a figure off its bound\n", failures);
        return 1;
    }
    return 0;
}
