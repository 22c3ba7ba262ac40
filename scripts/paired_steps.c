/* Two builds of libmrisph side by side in one process (docs/performance.md, "Paired steps").
 *
 *   paired_steps LIB_BEFORE LIB_AFTER MODE THREADS STEPS [SCALE [WARMUP [DIM]]]
 *
 * Loads both shared libraries (dlopen, each with its own symbols), sets up the same
 * Taylor-Green band case in each (docs/method.md, "Benchmark 2": 5,000 coarse and 20,000 fine
 * particles at SCALE 1, periodic, dt = 0.15 d_small / U; with DIM 3 the extruded vortex of
 * `mrisph-bench periodic-3d`, coarse spacing 1/28 over 8 coarse layers, 28,224 particles at
 * SCALE 1; with DIM duct the square duct of `mrisph-bench walls-3d --what cost`, 28 SCALE
 * spacings across, walls, from rest) and steps the two solvers in turn, the
 * order alternating from step to step, so that a machine whose speed drifts slows both alike.
 * MODE is fixed, variable or hybrid; THREADS one count for both, or BEFORE,AFTER (e.g. 1,2
 * with one library twice gives the two-thread speed-up); WARMUP steps (default 0) are taken by
 * both first, untimed (the main job's particles leave the lattice as the vortex turns). Prints each build's wall time and
 * phase times per step, the ratios after / before (of the totals, and the median and
 * quartiles of the per-step ratios), and whether the two final states are bitwise equal.
 * Both libraries must export this ABI version's functions used below. */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "mrisph.h"

static const double PI = 3.14159265358979323846;
static const double RHO0 = 1000.0, U0 = 1.0, NU = 1e-6;

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The functions used, resolved in one library. */
typedef struct {
    const char *path;
    int (*particles_create_dim)(int, MrisphParticles **);
    int (*particles_add)(MrisphParticles *, size_t, const double *, const double *);
    int (*particles_set_periodic)(MrisphParticles *, double, double, double, double);
    int (*particles_set_periodic_3d)(MrisphParticles *, double, double, double, double, double, double);
    int (*particles_set_periodic_axes_3d)(MrisphParticles *, int, int, int, double, double, double, double,
                                          double, double);
    int (*particles_add_block_3d)(MrisphParticles *, int, double, double, double, double, double, double,
                                  double);
    int (*particles_len)(const MrisphParticles *, size_t *);
    int (*particles_set_threads)(MrisphParticles *, size_t);
    void (*particles_destroy)(MrisphParticles *);
    int (*solver_create)(const MrisphParticles *, MrisphSolver **);
    int (*solver_set_mr_mode)(MrisphSolver *, int);
    int (*solver_set_parameter)(MrisphSolver *, int, double);
    int (*solver_set_field)(MrisphSolver *, int, const double *, size_t);
    int (*solver_get_field)(const MrisphSolver *, int, double *, size_t);
    int (*solver_step)(MrisphSolver *, double);
    int (*solver_get_stats)(const MrisphSolver *, MrisphStats *);
    const char *(*last_error_message)(void);
    MrisphSolver *solver;
    double wall;
} Build;

static void resolve(void *handle, const char *path, const char *name, void *out) {
    void *f = dlsym(handle, name);
    if (!f) {
        fprintf(stderr, "paired_steps: %s has no %s\n", path, name);
        exit(2);
    }
    memcpy(out, &f, sizeof f);
}

static void load(Build *b, const char *path) {
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        fprintf(stderr, "paired_steps: %s\n", dlerror());
        exit(2);
    }
    b->path = path;
#define RESOLVE(field) resolve(h, path, "mrisph_" #field, &b->field)
    RESOLVE(particles_create_dim);
    RESOLVE(particles_add);
    RESOLVE(particles_set_periodic);
    RESOLVE(particles_set_periodic_3d);
    RESOLVE(particles_set_periodic_axes_3d);
    RESOLVE(particles_add_block_3d);
    RESOLVE(particles_len);
    RESOLVE(particles_set_threads);
    RESOLVE(particles_destroy);
    RESOLVE(solver_create);
    RESOLVE(solver_set_mr_mode);
    RESOLVE(solver_set_parameter);
    RESOLVE(solver_set_field);
    RESOLVE(solver_get_field);
    RESOLVE(solver_step);
    RESOLVE(solver_get_stats);
    RESOLVE(last_error_message);
#undef RESOLVE
}

static void check(const Build *b, int status, const char *what) {
    if (status != MRISPH_OK) {
        fprintf(stderr, "paired_steps: %s (%s): %s\n", what, b->path, b->last_error_message());
        exit(3);
    }
}

/* The band layout: cell centres of spacing d_large outside 0.25 <= y < 0.75, d_small inside. */
static size_t band_layout(double d_large, double d_small, double *pos, double *spacing) {
    size_t n = 0;
    for (int k = 0; k < 2; ++k) {
        double d = k == 0 ? d_large : d_small;
        size_t m = (size_t)floor(1.0 / d + 0.5);
        for (size_t j = 0; j < m; ++j) {
            double y = ((double)j + 0.5) * d;
            if ((y >= 0.25 && y < 0.75) != (k == 1)) continue;
            for (size_t i = 0; i < m; ++i) {
                if (pos) {
                    pos[2 * n] = ((double)i + 0.5) * d;
                    pos[2 * n + 1] = y;
                    spacing[n] = d;
                }
                ++n;
            }
        }
    }
    return n;
}

/* The band layout extruded along z over `layers` coarse spacings: each particle of spacing d
 * repeated at z = (k + 1/2) d up to the depth, the layers of one z after another (the
 * extruded vortex of src/cases/taylor_green_3d.rs). Returns the count; fills `out` (3 per
 * particle) and `spacing_out` when not NULL. */
static size_t extrude(size_t n, const double *pos, const double *spacing, double depth, double *out,
                      double *spacing_out) {
    size_t total = 0, most = 0;
    for (size_t i = 0; i < n; ++i) {
        size_t m = (size_t)floor(depth / spacing[i] + 0.5);
        if (m > most) most = m;
    }
    for (size_t k = 0; k < most; ++k) {
        for (size_t i = 0; i < n; ++i) {
            if (k >= (size_t)floor(depth / spacing[i] + 0.5)) continue;
            if (out) {
                out[3 * total] = pos[2 * i];
                out[3 * total + 1] = pos[2 * i + 1];
                out[3 * total + 2] = ((double)k + 0.5) * spacing[i];
                spacing_out[total] = spacing[i];
            }
            ++total;
        }
    }
    return total;
}

/* A solver of dimension `dim` on the `n` particles `pos` (dim values each), periodic on the
 * unit square (and [0, depth) along z), with the vortex of c_examples/taylor_green.c at t = 0
 * in every plane. */
static void set_up(Build *b, int mode, size_t threads, int dim, double depth, size_t n, const double *pos,
                   const double *d) {
    MrisphParticles *p = NULL;
    check(b, b->particles_create_dim(dim, &p), "particles_create_dim");
    check(b, b->particles_add(p, n, pos, d), "particles_add");
    if (dim == 3)
        check(b, b->particles_set_periodic_3d(p, 0.0, 0.0, 0.0, 1.0, 1.0, depth), "particles_set_periodic_3d");
    else
        check(b, b->particles_set_periodic(p, 0.0, 0.0, 1.0, 1.0), "particles_set_periodic");
    check(b, b->particles_set_threads(p, threads), "particles_set_threads");
    check(b, b->solver_create(p, &b->solver), "solver_create");
    b->particles_destroy(p);
    check(b, b->solver_set_mr_mode(b->solver, mode), "solver_set_mr_mode");
    check(b, b->solver_set_parameter(b->solver, MRISPH_PARAM_DENSITY, RHO0), "density");
    check(b, b->solver_set_parameter(b->solver, MRISPH_PARAM_VISCOSITY, NU), "viscosity");
    double *vel = malloc((size_t)dim * n * sizeof *vel), *pr = malloc(n * sizeof *pr);
    if (!vel || !pr) exit(4);
    for (size_t i = 0; i < n; ++i) {
        double x = pos[dim * i], y = pos[dim * i + 1];
        vel[dim * i] = -U0 * cos(2 * PI * x) * sin(2 * PI * y);
        vel[dim * i + 1] = U0 * sin(2 * PI * x) * cos(2 * PI * y);
        if (dim == 3) vel[dim * i + 2] = 0.0;
        pr[i] = -0.25 * RHO0 * U0 * U0 * (cos(4 * PI * x) + cos(4 * PI * y));
    }
    check(b, b->solver_set_field(b->solver, MRISPH_FIELD_VELOCITY, vel, (size_t)dim * n), "velocity");
    check(b, b->solver_set_field(b->solver, MRISPH_FIELD_PRESSURE, pr, n), "pressure");
    free(vel);
    free(pr);
}

/* The square duct of `mrisph-bench walls-3d --what cost` (src/cases/duct.rs, uniform layout):
 * side 1 m, `n` spacings across it, period 1 m along x, walls of three layers at y = 0, 1 and
 * z = 0, 1, nu = 0.1 m^2/s, driven from rest by the body force for a centre-line speed of
 * 1 m/s. Returns the particle count. */
static const double DUCT_NU = 0.1, DUCT_FORCE = 0.1 / 0.0736713533;

static size_t set_up_duct(Build *b, int mode, size_t threads, size_t n) {
    const double d = 1.0 / (double)n, t = 3.0 * d;
    MrisphParticles *p = NULL;
    check(b, b->particles_create_dim(3, &p), "particles_create_dim");
    check(b, b->particles_add_block_3d(p, MRISPH_KIND_FLUID, 0, 0, 0, 1, 1, 1, d), "fluid block");
    const double walls[4][6] = {{0, -t, -t, 1, 0, 1 + t},
                                {0, 1, -t, 1, 1 + t, 1 + t},
                                {0, 0, -t, 1, 1, 0},
                                {0, 0, 1, 1, 1, 1 + t}};
    for (int w = 0; w < 4; ++w)
        check(b, b->particles_add_block_3d(p, MRISPH_KIND_WALL, walls[w][0], walls[w][1], walls[w][2],
                                           walls[w][3], walls[w][4], walls[w][5], d), "wall block");
    check(b, b->particles_set_periodic_axes_3d(p, 1, 0, 0, 0, 0, 0, 1, 1, 1), "periodic axes");
    check(b, b->particles_set_threads(p, threads), "particles_set_threads");
    size_t count = 0;
    check(b, b->particles_len(p, &count), "particles_len");
    check(b, b->solver_create(p, &b->solver), "solver_create");
    b->particles_destroy(p);
    check(b, b->solver_set_mr_mode(b->solver, mode), "solver_set_mr_mode");
    check(b, b->solver_set_parameter(b->solver, MRISPH_PARAM_DENSITY, RHO0), "density");
    check(b, b->solver_set_parameter(b->solver, MRISPH_PARAM_VISCOSITY, DUCT_NU), "viscosity");
    check(b, b->solver_set_parameter(b->solver, MRISPH_PARAM_GRAVITY_X, DUCT_FORCE), "body force");
    return count;
}

static int by_value(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB_BEFORE LIB_AFTER fixed|variable|hybrid THREADS[,THREADS] STEPS [SCALE [WARMUP [DIM]]]\n", argv[0]);
        return 2;
    }
    int mode = !strcmp(argv[3], "fixed") ? MRISPH_MR_FIXED
             : !strcmp(argv[3], "variable") ? MRISPH_MR_VARIABLE
             : !strcmp(argv[3], "hybrid") ? MRISPH_MR_HYBRID : -1;
    long threads[2] = {atol(argv[4]), 0};
    const char *comma = strchr(argv[4], ',');
    threads[1] = comma ? atol(comma + 1) : threads[0];
    long steps = atol(argv[5]);
    double scale = argc > 6 ? atof(argv[6]) : 1.0;
    long warmup = argc > 7 ? atol(argv[7]) : 0;
    int duct = argc > 8 && !strcmp(argv[8], "duct");
    int dim = duct ? 3 : argc > 8 ? atoi(argv[8]) : 2;
    if (mode < 0 || threads[0] < 1 || threads[1] < 1 || steps < 1 || !(scale > 0) || warmup < 0 ||
        (dim != 2 && dim != 3)) {
        fprintf(stderr, "paired_steps: bad mode, thread count, step count, scale, warm-up or dimension\n");
        return 2;
    }
    Build builds[2];
    double start_phase[2][5];
    load(&builds[0], argv[1]);
    load(&builds[1], argv[2]);
    /* 2-D: the benchmark's band case (25,000 particles at scale 1); 3-D: the extruded vortex
     * of `mrisph-bench periodic-3d` (coarse spacing 1/28, 8 coarse layers: 28,224 particles at
     * scale 1). */
    const double d_large = (dim == 3 ? 1.0 / 28.0 : 0.01) / scale, d_small = 0.5 * d_large;
    const double depth = 8.0 * d_large;
    size_t n2 = band_layout(d_large, d_small, NULL, NULL);
    double *pos2 = malloc(2 * n2 * sizeof *pos2), *d2 = malloc(n2 * sizeof *d2);
    if (!pos2 || !d2) return 4;
    band_layout(d_large, d_small, pos2, d2);
    size_t n = dim == 3 ? extrude(n2, pos2, d2, depth, NULL, NULL) : n2;
    double *pos = pos2, *d = d2;
    if (dim == 3) {
        pos = malloc(3 * n * sizeof *pos);
        d = malloc(n * sizeof *d);
        if (!pos || !d) return 4;
        extrude(n2, pos2, d2, depth, pos, d);
    }
    double *ratio = malloc((size_t)steps * sizeof *ratio);
    if (!ratio) return 4;
    for (int k = 0; k < 2; ++k) {
        if (duct)
            n = set_up_duct(&builds[k], mode, (size_t)threads[k], (size_t)floor(28.0 * scale + 0.5));
        else
            set_up(&builds[k], mode, (size_t)threads[k], dim, depth, n, pos, d);
        builds[k].wall = 0.0;
    }
    /* The duct's step: 0.125 d^2 / nu, as in `walls-3d --what cost`. */
    const double d_duct = 1.0 / floor(28.0 * scale + 0.5);
    const double dt = duct ? 0.125 * d_duct * d_duct / DUCT_NU : 0.15 * d_small / U0;
    for (long s = 0; s < warmup; ++s)
        for (int k = 0; k < 2; ++k) check(&builds[k], builds[k].solver_step(builds[k].solver, dt), "solver_step");
    for (int k = 0; k < 2; ++k) {
        MrisphStats st;
        memset(&st, 0, sizeof st);
        st.size = sizeof st;
        check(&builds[k], builds[k].solver_get_stats(builds[k].solver, &st), "solver_get_stats");
        start_phase[k][0] = st.time_prediction;
        start_phase[k][1] = st.time_ppe_build;
        start_phase[k][2] = st.time_ppe_solve;
        start_phase[k][3] = st.time_pressure_gradient;
        start_phase[k][4] = st.time_shifting;
    }
    for (long s = 0; s < steps; ++s) {
        double t[2];
        for (int q = 0; q < 2; ++q) {
            int k = s % 2 == 0 ? q : 1 - q;
            double t0 = now();
            check(&builds[k], builds[k].solver_step(builds[k].solver, dt), "solver_step");
            t[k] = now() - t0;
            builds[k].wall += t[k];
        }
        ratio[s] = t[1] / t[0];
    }
    qsort(ratio, (size_t)steps, sizeof *ratio, by_value);
    static const char *names[5] = {"prediction", "PPE build", "PPE solve", "p gradient", "shifting"};
    double phase[2][5];
    printf("%zu particles (%s), %s mode, %ld / %ld threads, %ld steps of each build after %ld, alternating\n",
           n, duct ? "3-D square duct" : dim == 3 ? "3-D extruded vortex" : "2-D band case", argv[3], threads[0], threads[1], steps, warmup);
    for (int k = 0; k < 2; ++k) {
        MrisphStats st;
        memset(&st, 0, sizeof st);
        st.size = sizeof st;
        check(&builds[k], builds[k].solver_get_stats(builds[k].solver, &st), "solver_get_stats");
        double v[5] = {st.time_prediction, st.time_ppe_build, st.time_ppe_solve,
                       st.time_pressure_gradient, st.time_shifting};
        printf("%-6s %8.2f ms per step:", k == 0 ? "before" : "after", 1e3 * builds[k].wall / (double)steps);
        for (int q = 0; q < 5; ++q) {
            phase[k][q] = v[q] - start_phase[k][q];
            printf("  %s %.2f", names[q], 1e3 * phase[k][q] / (double)steps);
        }
        printf("\n");
    }
    printf("after / before: total %.3f, per step median %.3f (quartiles %.3f-%.3f);",
           builds[1].wall / builds[0].wall, ratio[steps / 2], ratio[steps / 4], ratio[(3 * steps) / 4]);
    for (int q = 0; q < 5; ++q) printf(" %s %.3f", names[q], phase[1][q] / phase[0][q]);
    printf("\n");
    int fields[3] = {MRISPH_FIELD_POSITION, MRISPH_FIELD_VELOCITY, MRISPH_FIELD_PRESSURE};
    size_t lens[3] = {(size_t)dim * n, (size_t)dim * n, n};
    double *a = malloc((size_t)dim * n * sizeof *a), *b = malloc((size_t)dim * n * sizeof *b);
    if (!a || !b) return 4;
    int same = 1;
    for (int f = 0; f < 3; ++f) {
        check(&builds[0], builds[0].solver_get_field(builds[0].solver, fields[f], a, lens[f]), "get_field");
        check(&builds[1], builds[1].solver_get_field(builds[1].solver, fields[f], b, lens[f]), "get_field");
        same &= memcmp(a, b, lens[f] * sizeof *a) == 0;
    }
    printf("final states (positions, velocity, pressure) bitwise equal: %s\n", same ? "yes" : "no");
    return 0;
}
