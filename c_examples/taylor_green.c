/*
 * Benchmark 2 of mrisph (docs/method.md, "Benchmark 2"): the Taylor-Green vortex at Re = 1e6 on the
 * two-resolution band layout, in the fixed, variable and hybrid MR modes side by side.
 *
 *   u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y),
 *   p = -(rho0 U^2 / 4) e^{2bt} (cos(4 pi x) + cos(4 pi y)),  b = -8 pi^2 nu,
 *
 * periodic [0,1]^2, rho0 = 1000, U = 1, nu = 1e-6. Coarse particles (d = 0.01/s) for y < 0.25 and
 * y >= 0.75, fine ones (d = 0.005/s) in between; s = 1 gives 25,000 particles.
 *
 * Usage: taylor_green [options]
 *   --mode M         fixed, variable, hybrid or all (default all)
 *   --scale S        resolution scale (default 1; 25 S must be a whole number)
 *   --t-end T        end time in s (default 2)
 *   --dt DT          time step (default the CFL rule 0.15 d_small / U)
 *   --threads N      worker threads (default 0: every core)
 *   --own-scale A    hybrid mode's own-scale shifting coefficient (default: the library's)
 *   --ppe NAME       PPE solver: amg (the library's default), jacobi or lu
 *   --out DIR        output directory (default output/taylor_green)
 *   --vtk-interval I write the VTK series every I simulated seconds (default 0.1; 0: none)
 *   --min-energy R   fail (exit 1) if E_k/E_k,exact at the end is below R (default: no check)
 *   --max-pressure E fail (exit 1) if the pressure relative L2 at the end exceeds E
 *
 * At t = 1 s and 2 s (and at the end time if it is neither) it writes
 * DIR/pressure_<mode>_t<time>.csv (x, y, spacing, p, p_exact; both with zero volume-weighted
 * mean) and records the figures of merit: E_k/E_k,exact, relative L2 of velocity and of pressure,
 * maximum pressure error in the interface bands |y - 0.25|, |y - 0.75| < 2 h_large (over the
 * largest exact |p|). It prints them, and the per-phase wall time per step and in total in the
 * layout of the source paper's Table 1, and writes the same numbers to DIR/summary.json.
 * It also writes DIR/pressure_t<time>.png (one panel per mode, fixed diverging scale
 * +-(rho0 U^2 / 2) e^{2bt}), DIR/pressure_error_t<time>.png (|p - p_exact|, 0 to 5 % of that
 * amplitude) and, per mode, the VTK series DIR/<mode>.pvd with DIR/<mode>_NNNNNN.vtp for ParaView.
 * Progress goes to stdout: one updating line on a terminal, plain lines otherwise.
 * Exit status: 0 on success, 1 when a check fails, 2 on a usage or library error (a failed step
 * included).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "mrisph.h"

static const double PI = 3.14159265358979323846;
static const double RHO0 = 1000.0, U0 = 1.0, NU = 1e-6;

typedef struct {
    double time, energy_ratio, velocity_error, pressure_error, band_pressure_error;
} Figures;

typedef struct {
    const char *name;
    int code;
    int ran, failed;
    size_t n_figures;
    Figures figures[3];
    double *positions[3], *pressure[3], *exact[3]; /* per recorded time, for the PNG maps */
    MrisphStats stats;
    double energy_start, time_reached; /* E_k(0) (J per metre of depth) and the time reached */
    double output_seconds, wall_seconds;
    size_t steps;
} ModeRun;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void exact_velocity(double x, double y, double t, double *u, double *v) {
    double e = U0 * exp(-8.0 * PI * PI * NU * t);
    *u = -e * cos(2 * PI * x) * sin(2 * PI * y);
    *v = e * sin(2 * PI * x) * cos(2 * PI * y);
}

static double exact_pressure(double x, double y, double t) {
    return -0.25 * RHO0 * U0 * U0 * exp(-16.0 * PI * PI * NU * t) * (cos(4 * PI * x) + cos(4 * PI * y));
}

static double wrap(double c) { return c - floor(c); }

/* Lattice-cell centres (i + 1/2) d in [0, 1). */
static size_t centres(double d, double *out) {
    size_t m = (size_t)floor(1.0 / d + 0.5);
    for (size_t i = 0; out && i < m; ++i) out[i] = ((double)i + 0.5) * d;
    return m;
}

static size_t band_layout(double d_large, double d_small, double **pos, double **spacing) {
    size_t ml = centres(d_large, NULL), ms = centres(d_small, NULL);
    size_t cap = ml * ml + ms * ms;
    *pos = malloc(2 * cap * sizeof(double));
    *spacing = malloc(cap * sizeof(double));
    double *c = malloc((ms > ml ? ms : ml) * sizeof(double));
    if (!*pos || !*spacing || !c) return 0;
    size_t n = 0;
    for (int k = 0; k < 2; ++k) {
        double d = k == 0 ? d_large : d_small;
        size_t m = centres(d, c);
        for (size_t j = 0; j < m; ++j) {
            int fine = c[j] >= 0.25 && c[j] < 0.75;
            if (fine != (k == 1)) continue;
            for (size_t i = 0; i < m; ++i) {
                (*pos)[2 * n] = c[i];
                (*pos)[2 * n + 1] = c[j];
                (*spacing)[n++] = d;
            }
        }
    }
    free(c);
    return n;
}

/* Figures of merit of the state (pos, vel, p) at time t; fills pe with the exact pressure
 * (mean removed) and p_out with the numerical pressure (mean removed). */
static Figures figures(size_t n, const double *pos, const double *vel, const double *p,
                       const double *d, double t, double band, double *pe, double *p_out) {
    double ek = 0, ek_exact = 0, du2 = 0, pe_sum = 0, p_sum = 0, vol = 0;
    for (size_t i = 0; i < n; ++i) {
        double x = wrap(pos[2 * i]), y = wrap(pos[2 * i + 1]), v = d[i] * d[i], ue, ve;
        exact_velocity(x, y, t, &ue, &ve);
        ek += 0.5 * v * (vel[2 * i] * vel[2 * i] + vel[2 * i + 1] * vel[2 * i + 1]);
        ek_exact += 0.5 * v * (ue * ue + ve * ve);
        du2 += v * ((vel[2 * i] - ue) * (vel[2 * i] - ue) + (vel[2 * i + 1] - ve) * (vel[2 * i + 1] - ve));
        pe[i] = exact_pressure(x, y, t);
        pe_sum += v * pe[i];
        p_sum += v * p[i];
        vol += v;
    }
    double e2 = 0, x2 = 0, band_max = 0, exact_max = 0;
    for (size_t i = 0; i < n; ++i) {
        double v = d[i] * d[i], y = wrap(pos[2 * i + 1]);
        pe[i] -= pe_sum / vol;
        p_out[i] = p[i] - p_sum / vol;
        double e = p_out[i] - pe[i];
        e2 += v * e * e;
        x2 += v * pe[i] * pe[i];
        if (fabs(pe[i]) > exact_max) exact_max = fabs(pe[i]);
        if ((fabs(y - 0.25) < band || fabs(y - 0.75) < band) && fabs(e) > band_max) band_max = fabs(e);
    }
    Figures f = {t, ek / ek_exact, sqrt(du2 / (2.0 * ek_exact)), sqrt(e2 / x2), band_max / exact_max};
    return f;
}

#define CHECK(call)                                                                      \
    do {                                                                                 \
        int status_ = (call);                                                            \
        if (status_ != MRISPH_OK) {                                                      \
            fprintf(stderr, "%s failed: %s (%s)\n", #call, mrisph_last_error_message(),     \
                    mrisph_status_name(status_));                                        \
            return -1;                                                                   \
        }                                                                                \
    } while (0)

typedef struct {
    double scale, t_end, dt, own_scale, vtk_interval;
    long threads;
    const char *out;
    int ppe; /* an MRISPH_PPE_* code, or -1 for the library's default */
} Options;

/* The library's messages (warnings and errors) go to stderr with the mode's name. */
static void log_to_stderr(int level, const char *message, void *user_data) {
    fprintf(stderr, "[%s] mrisph %s: %s\n", (const char *)user_data,
            level == MRISPH_LOG_ERROR ? "error" : "warning", message);
}

/* Progress: an updating line on a terminal, a plain line every 5 % otherwise. */
static void progress(const char *mode, size_t k, size_t steps, double t, double elapsed, int last) {
    static int tty = -1;
    if (tty < 0) tty = isatty(STDOUT_FILENO);
    double rate = elapsed > 0 ? (double)k / elapsed : 0.0;
    double left = rate > 0 ? (double)(steps - k) / rate : 0.0;
    if (tty) {
        printf("\r[%s] step %zu / %zu  t = %.3f s  %.2f steps/s  %.0f s left   ", mode, k, steps, t, rate, left);
        if (last) printf("\n");
        fflush(stdout);
    } else if (last || k % (steps / 20 > 0 ? steps / 20 : 1) == 0) {
        printf("[%s] step %zu / %zu, t = %.3f s, %.2f steps/s, %.0f s left\n", mode, k, steps, t, rate, left);
        fflush(stdout);
    }
}

/* Closes a file written to `path`: 0, or -1 with a message when a write or the close failed. */
static int close_written(FILE *f, const char *path) {
    int failed = ferror(f);
    if (fclose(f) != 0 || failed) {
        fprintf(stderr, "cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    return 0;
}

static int write_pressure_csv(const char *dir, const char *mode, double t, size_t n,
                              const double *pos, const double *d, const double *p,
                              const double *pe) {
    char path[4096];
    snprintf(path, sizeof path, "%s/pressure_%s_t%.3f.csv", dir, mode, t);
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    fprintf(f, "x,y,spacing,p,p_exact\n");
    for (size_t i = 0; i < n; ++i)
        fprintf(f, "%.10g,%.10g,%.10g,%.10g,%.10g\n", wrap(pos[2 * i]), wrap(pos[2 * i + 1]), d[i], p[i], pe[i]);
    return close_written(f, path);
}

/* Runs one mode; returns 0, or -1 on a library error. */
static int run_mode(ModeRun *run, const Options *o, size_t n, const double *pos0, const double *d) {
    const double d_large = 0.01 / o->scale, d_small = 0.005 / o->scale;
    const double band = 2.0 * 1.3 * d_large;
    double dt = o->dt > 0 ? o->dt : 0.15 * d_small / U0;
    size_t steps = (size_t)ceil(o->t_end / dt - 1e-9);
    dt = o->t_end / (double)steps;

    MrisphParticles *p = NULL;
    MrisphSolver *s = NULL;
    double *vel = malloc(2 * n * sizeof(double)), *pr = malloc(n * sizeof(double));
    double *pos = malloc(2 * n * sizeof(double)), *pe = malloc(n * sizeof(double));
    double *pm = malloc(n * sizeof(double));
    if (!vel || !pr || !pos || !pe || !pm) return -1;
    CHECK(mrisph_particles_create(&p));
    CHECK(mrisph_particles_add(p, n, pos0, d));
    CHECK(mrisph_particles_set_periodic(p, 0.0, 0.0, 1.0, 1.0));
    CHECK(mrisph_particles_set_threads(p, (size_t)o->threads));
    CHECK(mrisph_solver_create(p, &s));
    mrisph_particles_destroy(p);
    CHECK(mrisph_solver_set_mr_mode(s, run->code));
    CHECK(mrisph_solver_set_parameter(s, MRISPH_PARAM_DENSITY, RHO0));
    CHECK(mrisph_solver_set_parameter(s, MRISPH_PARAM_VISCOSITY, NU));
    if (o->own_scale >= 0)
        CHECK(mrisph_solver_set_parameter(s, MRISPH_PARAM_SHIFTING_OWN_SCALE, o->own_scale));
    if (o->ppe >= 0) CHECK(mrisph_solver_set_parameter(s, MRISPH_PARAM_PPE_SOLVER, o->ppe));
    for (size_t i = 0; i < n; ++i) {
        exact_velocity(pos0[2 * i], pos0[2 * i + 1], 0.0, &vel[2 * i], &vel[2 * i + 1]);
        pr[i] = exact_pressure(pos0[2 * i], pos0[2 * i + 1], 0.0);
    }
    CHECK(mrisph_solver_set_field(s, MRISPH_FIELD_VELOCITY, vel, 2 * n));
    CHECK(mrisph_solver_set_field(s, MRISPH_FIELD_PRESSURE, pr, n));
    run->energy_start = 0.0; /* as the library's energy budget counts it: rho0 d^2 |u|^2 / 2 */
    for (size_t i = 0; i < n; ++i)
        run->energy_start += 0.5 * RHO0 * d[i] * d[i] * (vel[2 * i] * vel[2 * i] + vel[2 * i + 1] * vel[2 * i + 1]);
    CHECK(mrisph_solver_set_log_callback(s, log_to_stderr, (void *)run->name, MRISPH_LOG_WARNING));
    MrisphVtkSeries *series = NULL;
    size_t vtk_every = 0;
    if (o->vtk_interval > 0) {
        char pvd[4096];
        snprintf(pvd, sizeof pvd, "%s/%s.pvd", o->out, run->name);
        CHECK(mrisph_vtk_series_create(pvd, &series));
        vtk_every = (size_t)floor(o->vtk_interval / dt + 0.5);
        if (vtk_every == 0) vtk_every = 1;
        CHECK(mrisph_vtk_series_write(series, s));
    }

    const double outputs[2] = {1.0, 2.0};
    double start = now();
    printf("[%s] %zu particles, dt = %.4g s, %zu steps to t = %g s\n", run->name, n, dt, steps, o->t_end);
    for (size_t k = 1; k <= steps; ++k) {
        if (mrisph_solver_step(s, dt) != MRISPH_OK) {
            fprintf(stderr, "[%s] step %zu failed: %s\n", run->name, k, mrisph_last_error_message());
            run->failed = 1;
            break;
        }
        double t = (double)k * dt;
        int record = k == steps;
        for (int m = 0; m < 2; ++m) record |= fabs(t - outputs[m]) < 0.5 * dt;
        progress(run->name, k, steps, t, now() - start, k == steps);
        if (series && (k % vtk_every == 0 || k == steps)) CHECK(mrisph_vtk_series_write(series, s));
        if (!record || run->n_figures >= 3) continue;
        double t0 = now();
        CHECK(mrisph_solver_get_field(s, MRISPH_FIELD_POSITION, pos, 2 * n));
        CHECK(mrisph_solver_get_field(s, MRISPH_FIELD_VELOCITY, vel, 2 * n));
        CHECK(mrisph_solver_get_field(s, MRISPH_FIELD_PRESSURE, pr, n));
        Figures f = figures(n, pos, vel, pr, d, t, band, pe, pm);
        size_t slot = run->n_figures;
        run->positions[slot] = malloc(2 * n * sizeof(double));
        run->pressure[slot] = malloc(n * sizeof(double));
        run->exact[slot] = malloc(n * sizeof(double));
        if (!run->positions[slot] || !run->pressure[slot] || !run->exact[slot]) return -1;
        for (size_t i = 0; i < n; ++i) {
            run->positions[slot][2 * i] = wrap(pos[2 * i]);
            run->positions[slot][2 * i + 1] = wrap(pos[2 * i + 1]);
            run->pressure[slot][i] = pm[i];
            run->exact[slot][i] = pe[i];
        }
        run->figures[run->n_figures++] = f;
        if (write_pressure_csv(o->out, run->name, t, n, pos, d, pm, pe) != 0) return -1;
        run->output_seconds += now() - t0;
    }
    run->wall_seconds = now() - start;
    mrisph_vtk_series_destroy(series);
    run->stats.size = sizeof run->stats;
    CHECK(mrisph_solver_get_stats(s, &run->stats));
    CHECK(mrisph_solver_time(s, &run->time_reached));
    run->steps = (size_t)run->stats.steps;
    run->ran = 1;
    mrisph_solver_destroy(s);
    free(vel);
    free(pr);
    free(pos);
    free(pe);
    free(pm);
    return 0;
}

static void print_tables(const ModeRun *runs, int count, size_t n) {
    printf("\nFigures of merit (volume weighted; pressure with its mean removed)\n");
    printf("%-9s %7s %12s %12s %12s %14s\n", "mode", "t [s]", "Ek/Ek,exact", "vel rel L2", "p rel L2", "band max p err");
    for (int r = 0; r < count; ++r) {
        if (!runs[r].ran) continue;
        for (size_t k = 0; k < runs[r].n_figures; ++k) {
            const Figures *f = &runs[r].figures[k];
            printf("%-9s %7.3f %12.5f %12.3e %12.3e %14.3e\n", runs[r].name, f->time, f->energy_ratio,
                   f->velocity_error, f->pressure_error, f->band_pressure_error);
        }
    }
    printf("\nWall time per step [s] (%zu particles; cf. the source paper's Table 1)\n", n);
    printf("%-26s", "phase");
    for (int r = 0; r < count; ++r)
        if (runs[r].ran) printf(" %12s", runs[r].name);
    printf("\n");
    const char *rows[] = {"prediction", "correction", "  PPE build", "  PPE solve", "  pressure gradient",
                          "shifting", "output", "total", "total run [s]", "mean PPE iterations",
                          "PPE non-zeros (last)", "stencil fallbacks (last)"};
    for (int k = 0; k < 12; ++k) {
        printf("%-26s", rows[k]);
        for (int r = 0; r < count; ++r) {
            if (!runs[r].ran) continue;
            const MrisphStats *s = &runs[r].stats;
            double steps = runs[r].steps ? (double)runs[r].steps : 1.0;
            double out = (s->time_output + runs[r].output_seconds);
            double total = s->time_prediction + s->time_correction + s->time_shifting + out;
            double v[12] = {s->time_prediction / steps, s->time_correction / steps, s->time_ppe_build / steps,
                            s->time_ppe_solve / steps, s->time_pressure_gradient / steps,
                            s->time_shifting / steps, out / steps, total / steps, total,
                            (double)s->total_ppe_iterations / steps, (double)s->last_ppe_nonzeros,
                            (double)s->last_fallbacks};
            if (k >= 9) printf(" %12.0f", v[k]);
            else printf(" %12.4g", v[k]);
        }
        printf("\n");
    }
    printf("\nKinetic-energy budget: change per second of simulated time / E_k(0)\n");
    printf("%-10s %12s %12s %12s %12s %12s\n", "mode", "prediction", "projection", "filter", "shifting", "total");
    for (int r = 0; r < count; ++r) {
        if (!runs[r].ran || runs[r].time_reached <= 0.0) continue;
        const MrisphStats *s = &runs[r].stats;
        double k = 1.0 / (runs[r].time_reached * runs[r].energy_start);
        printf("%-10s %+12.3e %+12.3e %+12.3e %+12.3e %+12.3e\n", runs[r].name, s->energy_prediction * k,
               s->energy_projection * k, s->energy_filter * k, s->energy_shifting * k,
               (s->energy_prediction + s->energy_projection + s->energy_filter + s->energy_shifting) * k);
    }
    int fixed = -1;
    for (int r = 0; r < count; ++r)
        if (runs[r].ran && runs[r].code == MRISPH_MR_FIXED) fixed = r;
    if (fixed >= 0) {
        const MrisphStats *f = &runs[fixed].stats;
        double ft = (f->time_prediction + f->time_correction + f->time_shifting) / (double)runs[fixed].steps;
        double fc = f->time_correction / (double)runs[fixed].steps;
        for (int r = 0; r < count; ++r) {
            if (!runs[r].ran || r == fixed) continue;
            const MrisphStats *s = &runs[r].stats;
            double t = (s->time_prediction + s->time_correction + s->time_shifting) / (double)runs[r].steps;
            printf("%s / fixed: per step %.3f, correction %.3f\n", runs[r].name, t / ft,
                   s->time_correction / (double)runs[r].steps / fc);
        }
    }
}

static int write_summary(const char *dir, const ModeRun *runs, int count, size_t n, const Options *o) {
    char path[4096];
    snprintf(path, sizeof path, "%s/summary.json", dir);
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    fprintf(f, "{\n  \"case\": \"taylor_green\",\n  \"particles\": %zu,\n  \"scale\": %g,\n  \"t_end\": %g,\n  \"modes\": [\n",
            n, o->scale, o->t_end);
    int first = 1;
    for (int r = 0; r < count; ++r) {
        if (!runs[r].ran) continue;
        const MrisphStats *s = &runs[r].stats;
        double steps = runs[r].steps ? (double)runs[r].steps : 1.0;
        double out = s->time_output + runs[r].output_seconds;
        fprintf(f, "%s    {\n      \"mode\": \"%s\",\n      \"completed\": %s,\n      \"steps\": %zu,\n", first ? "" : ",\n",
                runs[r].name, runs[r].failed ? "false" : "true", runs[r].steps);
        first = 0;
        fprintf(f, "      \"figures\": [");
        for (size_t k = 0; k < runs[r].n_figures; ++k) {
            const Figures *g = &runs[r].figures[k];
            fprintf(f, "%s\n        {\"t\": %.6g, \"energy_ratio\": %.8g, \"velocity_rel_l2\": %.6g, \"pressure_rel_l2\": %.6g, \"band_max_pressure_error\": %.6g}",
                    k ? "," : "", g->time, g->energy_ratio, g->velocity_error, g->pressure_error, g->band_pressure_error);
        }
        fprintf(f, "\n      ],\n      \"seconds_per_step\": {\"prediction\": %.6g, \"correction\": %.6g, \"ppe_build\": %.6g, \"ppe_solve\": %.6g, \"pressure_gradient\": %.6g, \"shifting\": %.6g, \"output\": %.6g, \"total\": %.6g},\n",
                s->time_prediction / steps, s->time_correction / steps, s->time_ppe_build / steps, s->time_ppe_solve / steps,
                s->time_pressure_gradient / steps, s->time_shifting / steps, out / steps,
                (s->time_prediction + s->time_correction + s->time_shifting + out) / steps);
        double k = runs[r].time_reached > 0.0 ? 1.0 / (runs[r].time_reached * runs[r].energy_start) : 0.0;
        fprintf(f, "      \"energy_budget_per_second_over_initial\": {\"prediction\": %.6g, \"projection\": %.6g, \"filter\": %.6g, \"shifting\": %.6g},\n",
                s->energy_prediction * k, s->energy_projection * k, s->energy_filter * k, s->energy_shifting * k);
        fprintf(f, "      \"run_seconds\": %.6g,\n      \"mean_ppe_iterations\": %.6g,\n      \"max_ppe_residual\": %.6g,\n      \"ppe_nonzeros\": %llu,\n      \"total_fallbacks\": %llu\n    }",
                runs[r].wall_seconds, (double)s->total_ppe_iterations / steps, s->max_ppe_residual,
                (unsigned long long)s->last_ppe_nonzeros, (unsigned long long)s->total_fallbacks);
    }
    fprintf(f, "\n  ]\n}\n");
    return close_written(f, path);
}

/* Pressure and pressure-error maps at each recorded time, one panel per mode. */
static int write_maps(const char *dir, ModeRun *runs, size_t n, const double *d) {
    for (size_t k = 0; k < 3; ++k) {
        MrisphPanel panels[3], errors[3];
        double *err[3] = {NULL, NULL, NULL};
        char titles[3][64];
        size_t count = 0;
        double t = 0;
        for (int r = 0; r < 3; ++r) {
            if (!runs[r].ran || runs[r].n_figures <= k) continue;
            t = runs[r].figures[k].time;
            snprintf(titles[count], sizeof titles[count], "%s, t = %.2f s", runs[r].name, t);
            err[count] = malloc(n * sizeof(double));
            if (!err[count]) return -1;
            for (size_t i = 0; i < n; ++i) err[count][i] = fabs(runs[r].pressure[k][i] - runs[r].exact[k][i]);
            MrisphPanel p = {titles[count], n, runs[r].positions[k], d, runs[r].pressure[k]};
            panels[count] = p;
            errors[count] = p;
            errors[count].values = err[count];
            ++count;
        }
        if (!count) break;
        double amplitude = 0.5 * RHO0 * U0 * U0 * exp(-16.0 * PI * PI * NU * t);
        char path[4096];
        snprintf(path, sizeof path, "%s/pressure_t%.3f.png", dir, t);
        int status = mrisph_write_png(path, count, panels, MRISPH_COLOUR_MAP_DIVERGING, -amplitude,
                                      amplitude, "p [Pa]", 400);
        if (status == MRISPH_OK) {
            snprintf(path, sizeof path, "%s/pressure_error_t%.3f.png", dir, t);
            status = mrisph_write_png(path, count, errors, MRISPH_COLOUR_MAP_SEQUENTIAL, 0.0,
                                      0.05 * amplitude, "|p-p_exact|", 400);
        }
        for (size_t c = 0; c < count; ++c) free(err[c]);
        if (status != MRISPH_OK) {
            fprintf(stderr, "mrisph_write_png failed: %s\n", mrisph_last_error_message());
            return -1;
        }
    }
    return 0;
}

static void usage(const char *prog) {
    fprintf(stderr,
            "usage: %s [--mode fixed|variable|hybrid|all] [--scale S] [--t-end T] [--dt DT]\n"
            "          [--threads N] [--own-scale A] [--ppe amg|jacobi|lu] [--out DIR]\n"
            "          [--vtk-interval I] [--min-energy R] [--max-pressure E]\n",
            prog);
}

int main(int argc, char **argv) {
    Options o = {1.0, 2.0, -1.0, -1.0, 0.1, 0, "output/taylor_green", -1};
    const char *mode = "all";
    double min_energy = -1, max_pressure = -1;
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        if (i + 1 >= argc) {
            usage(argv[0]);
            return strcmp(a, "--help") && strcmp(a, "-h") ? 2 : 0;
        }
        const char *v = argv[++i];
        if (!strcmp(a, "--mode")) mode = v;
        else if (!strcmp(a, "--scale")) o.scale = atof(v);
        else if (!strcmp(a, "--t-end")) o.t_end = atof(v);
        else if (!strcmp(a, "--dt")) o.dt = atof(v);
        else if (!strcmp(a, "--threads")) o.threads = atol(v);
        else if (!strcmp(a, "--own-scale")) o.own_scale = atof(v);
        else if (!strcmp(a, "--ppe")) {
            if (!strcmp(v, "amg")) o.ppe = MRISPH_PPE_BICGSTAB_AMG;
            else if (!strcmp(v, "jacobi")) o.ppe = MRISPH_PPE_BICGSTAB_JACOBI;
            else if (!strcmp(v, "lu")) o.ppe = MRISPH_PPE_SPARSE_LU;
            else {
                fprintf(stderr, "unknown PPE solver '%s'\n", v);
                usage(argv[0]);
                return 2;
            }
        }
        else if (!strcmp(a, "--out")) o.out = v;
        else if (!strcmp(a, "--vtk-interval")) o.vtk_interval = atof(v);
        else if (!strcmp(a, "--min-energy")) min_energy = atof(v);
        else if (!strcmp(a, "--max-pressure")) max_pressure = atof(v);
        else {
            usage(argv[0]);
            return 2;
        }
    }
    double lines = 25.0 * o.scale;
    if (!(o.scale > 0) || fabs(lines - floor(lines + 0.5)) > 1e-9 || !(o.t_end > 0) || o.threads < 0) {
        fprintf(stderr, "the scale must make 25 S a whole number, and t-end and threads be positive\n");
        usage(argv[0]);
        return 2;
    }
    ModeRun runs[3];
    memset(runs, 0, sizeof runs);
    runs[0].name = "fixed", runs[0].code = MRISPH_MR_FIXED;
    runs[1].name = "variable", runs[1].code = MRISPH_MR_VARIABLE;
    runs[2].name = "hybrid", runs[2].code = MRISPH_MR_HYBRID;
    int selected[3] = {0, 0, 0}, any = 0;
    for (int r = 0; r < 3; ++r) selected[r] = !strcmp(mode, "all") || !strcmp(mode, runs[r].name), any |= selected[r];
    if (!any) {
        usage(argv[0]);
        return 2;
    }
    char parent[4096];
    snprintf(parent, sizeof parent, "%s", o.out);
    for (char *c = parent + 1; *c; ++c) {
        if (*c != '/') continue;
        *c = 0;
        mkdir(parent, 0777);
        *c = '/';
    }
    if (mkdir(o.out, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "cannot create %s: %s\n", o.out, strerror(errno));
        return 2;
    }
    double *pos, *d;
    size_t n = band_layout(0.01 / o.scale, 0.005 / o.scale, &pos, &d);
    if (!n) return 2;
    int status = 0;
    for (int r = 0; r < 3; ++r) {
        if (!selected[r]) continue;
        if (run_mode(&runs[r], &o, n, pos, d) != 0) return 2;
        if (runs[r].failed) status = 2;
    }
    print_tables(runs, 3, n);
    if (write_summary(o.out, runs, 3, n, &o) != 0) return 2;
    if (write_maps(o.out, runs, n, d) != 0) return 2;
    printf("\npressure fields (CSV, PNG), VTK series and summary.json written to %s\n", o.out);
    for (int r = 0; r < 3 && status == 0; ++r) {
        if (!runs[r].ran || !runs[r].n_figures) continue;
        const Figures *f = &runs[r].figures[runs[r].n_figures - 1];
        if (min_energy > 0 && f->energy_ratio < min_energy) {
            fprintf(stderr, "[%s] E_k ratio %.5f below %.5f\n", runs[r].name, f->energy_ratio, min_energy);
            status = 1;
        }
        if (max_pressure > 0 && f->pressure_error > max_pressure) {
            fprintf(stderr, "[%s] pressure error %.3e above %.3e\n", runs[r].name, f->pressure_error, max_pressure);
            status = 1;
        }
    }
    for (int r = 0; r < 3; ++r)
        for (size_t k = 0; k < runs[r].n_figures; ++k) {
            free(runs[r].positions[k]);
            free(runs[r].pressure[k]);
            free(runs[r].exact[k]);
        }
    free(pos);
    free(d);
    return status;
}
