/*
 * Benchmarks 3 to 6 of mrisph (docs/method.md; results in docs/walls.md): wall-bounded flows,
 * each on a uniform layout at the fine spacing (hybrid mode) and on a multi-resolution layout
 * (twice the spacing where the flow is smooth) in the fixed, variable and hybrid MR modes.
 *
 *   poiseuille  channel periodic in x, walls at y = 0 and H = 1 m, body force g_x = 8 nu U / H^2
 *               (nu = 0.1 m^2/s, U = 1 m/s, Re = 10) from rest; MR: fine within H/4 of each
 *               wall. Velocity rel L2 against the series solution (Morris, Fox and Zhu 1997) at
 *               t = 0.05, 0.2 and 0.8 H^2/nu, against the steady profile at the end, and the RMS
 *               wall-normal velocity over U.
 *   tank        still water of depth H = 1 m in a tank 2H wide, to t = 20 sqrt(H/g); MR: fine
 *               bottom half. Pressure rel L2 against rho g (h_s - y) (h_s: the mean height of
 *               the flagged particles) and against rho g (H - y), max |u| / sqrt(gH), surface
 *               height drift, misplaced flags, particles in a wall.
 *   wave        standing wave, tank L = 1 m wide, depth L/2, eta = 0.02 L cos(pi x / L) from
 *               rest, 4 linear periods; MR: fine band within L/8 of the surface. From the
 *               elevation at the left wall: the period of the first mode fitted by least
 *               squares (with its harmonic and the free second mode, see fit_elevation) and
 *               the intervals between down-crossings, against linear theory (a fit that
 *               leaves a residual above 0.1 A is reported as no standing wave); amplitude of
 *               the third interval over the first.
 *   dam         dam break, column a = 1 m wide and 2a high at the left wall of a tank 4a wide,
 *               to T = t sqrt(2g/a) = 8 (or the first refused step, or a suggested step below
 *               1e-3 of the first: blown up); MR: the column's lower quarter fine. Surge front
 *               Z/a against Koshizuka and Oka (1996) and Martin and Moyce (1952), pressure
 *               history at (4a, 0.2a), the highest fluid, the fluid above the walls and outside
 *               the tank at the end.
 *
 * Usage: wall_cases [options]
 *   --case C      poiseuille, tank, wave, dam or all (default all)
 *   --runs R      comma-separated: all (default: uniform hybrid + MR fixed, variable, hybrid),
 *                 uniform, mr (the three MR runs), or run names (mr_fixed, mr_variable, ...)
 *   --n N         fine spacings per unit length (defaults: 32, 40, 80, 40); every block edge
 *                 must fall on the lattice (the wave needs 0.8 N whole, and 0.1875 N with MR:
 *                 N a multiple of 80), else the set-up stops with the library's message
 *   --t-end T     end time in the case's unit (H^2/nu, sqrt(H/g), linear periods, T)
 *   --threads N   worker threads (default 2)
 *   --wave-amplitude A  the standing wave's amplitude over L (default 0.02; at most 0.05)
 *   --out DIR     output directory (default output/wall_cases)
 *   --set C=V     set parameter code C (an MRISPH_PARAM_* value) to V in every run; repeatable
 *   --check F<=B, --check F>=B  every run that gives figure F must meet the bound B (the
 *                 ctest cases use them); repeatable. Figures: poiseuille velocity_rel_l2 (the
 *                 largest of the three times), steady_rel_l2, wall_normal_rms_over_u; tank
 *                 pressure_rel_l2, max_speed_over_sqrt_gh, surface_drift (|relative|),
 *                 outside; wave fitted_period_error (|fitted / linear - 1|),
 *                 fit_residual_over_a, third_over_first; dam reached_T,
 *                 front_vs_koshizuka_oka, front_vs_martin_moyce (|worst| in 0.5 <= T <= 3),
 *                 outside_through_wall. A check no run gave a figure for fails.
 *
 * Per run it writes DIR/<case>_<run>.csv (the measured curve against its reference),
 * DIR/<case>_<run>_pressure.png and DIR/<case>_<run>_flags.png (pressure map with the walls;
 * fluid 0, wall 0.5, free surface 1), the VTK series DIR/<case>_<run>.pvd, and the figures to
 * stdout and DIR/summary.json. Every run steps with mrisph_solver_advance: the channel, tank and
 * wave with a fixed step (the last one shortened to land on the end time) and no retry, the dam
 * break with the library's default policy (suggested step at CFL 0.2, up to three retries at
 * half the step, blown up below 1e-3 of the first suggested step). Exit status: 0 when every run
 * finished, every file was written and every check met; 1 when a run stopped (a refused step,
 * reported with the library's message, or a blow-up), a file could not be written (the message
 * names it) or a check failed; 2 on a usage or set-up error.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "mrisph.h"

static const double PI = 3.14159265358979323846;
static const double RHO = 1000.0, G = 9.81;

typedef struct {
    const char *name;
    int uniform, mode;
} Run;

static const Run RUNS[4] = {{"uniform", 1, MRISPH_MR_HYBRID},
                            {"mr_fixed", 0, MRISPH_MR_FIXED},
                            {"mr_variable", 0, MRISPH_MR_VARIABLE},
                            {"mr_hybrid", 0, MRISPH_MR_HYBRID}};

/* A --check NAME<=BOUND or NAME>=BOUND: every run of the case that gives figure NAME must
 * meet it. */
typedef struct {
    char name[48];
    int at_most;
    double bound;
    int seen;
} Check;

typedef struct {
    const char *out;
    size_t threads;
    double t_end, wave_amplitude;
    int n;
    FILE *summary;
    int first_entry, failures, output_errors, check_failures;
    size_t n_sets, n_checks;
    int set_codes[16];
    double set_values[16];
    Check checks[16];
} Options;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int check(int status, const char *what) {
    if (status != MRISPH_OK)
        fprintf(stderr, "wall_cases: %s: %s: %s\n", what, mrisph_status_name(status),
                mrisph_last_error_message());
    return status;
}

/* A write's status: a failure is reported with the file and counted (exit status 1). */
static void output(Options *o, int status, const char *path) {
    if (status == MRISPH_OK) return;
    fprintf(stderr, "wall_cases: cannot write %s: %s: %s\n", path, mrisph_status_name(status),
            mrisph_last_error_message());
    o->output_errors++;
}

/* A figure of a run, printed against every --check that names it; a missed bound or a figure
 * that is not a number fails the check. */
static void figure(Options *o, const char *stem, const char *name, double value) {
    for (size_t k = 0; k < o->n_checks; ++k) {
        Check *c = &o->checks[k];
        if (strcmp(c->name, name)) continue;
        c->seen = 1;
        int ok = c->at_most ? value <= c->bound : value >= c->bound;
        printf("  check %s: %s = %.4g %s %.4g: %s\n", stem, name, value, c->at_most ? "<=" : ">=",
               c->bound, ok ? "ok" : "FAILED");
        if (!ok) o->check_failures++;
    }
}

/* The stepping options of the driver's runs: a fixed step, no retry (the channel, tank and
 * wave runs stop at the first refused step), and a host function after every step. */
static MrisphAdvanceOptions fixed_steps(double dt, MrisphStepCallback on_step, void *user_data) {
    MrisphAdvanceOptions a;
    a.size = sizeof a;
    mrisph_advance_options_default(&a);
    a.fixed_dt = dt, a.max_retries = 0, a.on_step = on_step, a.user_data = user_data;
    return a;
}

/* The state of a solver, read back through the field API. */
typedef struct {
    size_t n;
    double *pos, *vel, *p, *d, *kind, *surf;
} State;

static int read_state(const MrisphSolver *s, State *st) {
    size_t n = 0;
    if (check(mrisph_solver_field_len(s, MRISPH_FIELD_PRESSURE, &n), "field_len")) return 1;
    if (st->n != n) {
        /* Grow every array first; the count changes only when all of them did. */
        double **arrays[6] = {&st->pos, &st->vel, &st->p, &st->d, &st->kind, &st->surf};
        size_t widths[6] = {2, 2, 1, 1, 1, 1};
        for (int k = 0; k < 6; ++k) {
            double *grown = realloc(*arrays[k], widths[k] * n * sizeof(double));
            if (!grown) {
                fprintf(stderr, "wall_cases: out of memory for %zu particles\n", n);
                return 1;
            }
            *arrays[k] = grown;
        }
        st->n = n;
    }
    const int fields[6] = {MRISPH_FIELD_POSITION, MRISPH_FIELD_VELOCITY, MRISPH_FIELD_PRESSURE,
                           MRISPH_FIELD_SPACING,  MRISPH_FIELD_KIND,     MRISPH_FIELD_FREE_SURFACE};
    double *out[6] = {st->pos, st->vel, st->p, st->d, st->kind, st->surf};
    for (int k = 0; k < 6; ++k) {
        size_t len = (k < 2 ? 2 : 1) * n;
        if (check(mrisph_solver_get_field(s, fields[k], out[k], len), "get_field")) return 1;
    }
    return 0;
}

static void free_state(State *st) {
    free(st->pos), free(st->vel), free(st->p), free(st->d), free(st->kind), free(st->surf);
}

static int fluid(const State *st, size_t i) { return st->kind[i] == MRISPH_KIND_FLUID; }

/* Fluid bands [y0, y1) of spacing d over [0, lx). */
static int add_fluid(MrisphParticles *p, double lx, double y0, double y1, double d) {
    return check(mrisph_particles_add_block(p, MRISPH_KIND_FLUID, 0.0, y0, lx, y1, d), "add_block");
}

/* Wall layers of spacing d_wall giving a full support 2 k d_coarse (k = 1.3). */
static size_t wall_layers(double d_coarse, double d_wall) {
    return (size_t)ceil((2.0 * 1.3 * d_coarse - 0.5 * d_wall) / d_wall - 1e-9);
}

static MrisphSolver *make_solver(MrisphParticles *p, const Options *o, int mode, double nu,
                                 double gx, double gy) {
    MrisphSolver *s = NULL;
    if (check(mrisph_solver_create(p, &s), "solver_create")) return NULL;
    int e = mrisph_solver_set_mr_mode(s, mode);
    if (!e) e = mrisph_solver_set_threads(s, o->threads);
    if (!e) e = mrisph_solver_set_parameter(s, MRISPH_PARAM_DENSITY, RHO);
    if (!e) e = mrisph_solver_set_parameter(s, MRISPH_PARAM_VISCOSITY, nu);
    if (!e) e = mrisph_solver_set_parameter(s, MRISPH_PARAM_GRAVITY_X, gx);
    if (!e) e = mrisph_solver_set_parameter(s, MRISPH_PARAM_GRAVITY_Y, gy);
    for (size_t k = 0; k < o->n_sets && !e; ++k)
        e = mrisph_solver_set_parameter(s, o->set_codes[k], o->set_values[k]);
    if (check(e, "solver settings")) {
        mrisph_solver_destroy(s);
        return NULL;
    }
    return s;
}

/* Hydrostatic start under the surface height h(x) = h0 + a cos(pi x / l). */
static int hydrostatic(MrisphSolver *s, State *st, double h0, double a, double l) {
    if (read_state(s, st)) return 1;
    for (size_t i = 0; i < st->n; ++i) {
        double eta = h0 + a * cos(PI * st->pos[2 * i] / l) - st->pos[2 * i + 1];
        st->p[i] = fluid(st, i) && eta > 0 ? RHO * G * eta : 0.0;
    }
    return check(mrisph_solver_set_field(s, MRISPH_FIELD_PRESSURE, st->p, st->n), "set pressure");
}

static void pictures(Options *o, const char *stem, const State *st, double p_max) {
    char path[512];
    MrisphPanel panel = {stem, st->n, st->pos, st->d, st->p};
    snprintf(path, sizeof path, "%s/%s_pressure.png", o->out, stem);
    output(o, mrisph_write_png(path, 1, &panel, MRISPH_COLOUR_MAP_SEQUENTIAL, 0.0, p_max,
                               "pressure (Pa)", 512),
           path);
    double *flags = malloc(st->n * sizeof(double));
    snprintf(path, sizeof path, "%s/%s_flags.png", o->out, stem);
    if (!flags) {
        fprintf(stderr, "wall_cases: out of memory for %s\n", path);
        o->output_errors++;
        return;
    }
    for (size_t i = 0; i < st->n; ++i) flags[i] = fluid(st, i) ? st->surf[i] : 0.5;
    panel.values = flags;
    output(o, mrisph_write_png(path, 1, &panel, MRISPH_COLOUR_MAP_SEQUENTIAL, 0.0, 1.0,
                               "fluid 0, wall 0.5, free surface 1", 512),
           path);
    free(flags);
}

/* A VTK series, or NULL after reporting the failure. */
static MrisphVtkSeries *series_for(Options *o, const char *stem) {
    char path[512];
    MrisphVtkSeries *v = NULL;
    snprintf(path, sizeof path, "%s/%s.pvd", o->out, stem);
    output(o, mrisph_vtk_series_create(path, &v), path);
    return v;
}

/* The next frame of a series (none when the series could not be created: already counted). */
static void frame(Options *o, MrisphVtkSeries *v, const MrisphSolver *s, const char *stem) {
    if (!v) return;
    char what[128];
    snprintf(what, sizeof what, "the VTK series of %s", stem);
    output(o, mrisph_vtk_series_write(v, s), what);
}

/* A CSV curve file with its header line, or NULL after reporting the failure. */
static FILE *curve_file(Options *o, const char *stem, const char *header) {
    char path[512];
    snprintf(path, sizeof path, "%s/%s.csv", o->out, stem);
    FILE *f = fopen(path, "w");
    if (f) fprintf(f, "%s\n", header);
    else {
        fprintf(stderr, "wall_cases: cannot write %s: %s\n", path, strerror(errno));
        o->output_errors++;
    }
    return f;
}

/* Closes a curve file; a write that failed on the way (ferror) or at the close is reported. */
static void close_curve(Options *o, FILE *f, const char *stem) {
    if (!f) return;
    int bad = ferror(f);
    bad |= fclose(f) != 0;
    if (bad) {
        fprintf(stderr, "wall_cases: writing %s/%s.csv failed\n", o->out, stem);
        o->output_errors++;
    }
}

/* Steps of dt up to t, the last one shortened to land on t (mrisph_solver_advance with a
 * fixed step and no retry); 1 on a refused step. */
static int run_to(MrisphSolver *s, double t, double dt, const char *stem) {
    MrisphAdvanceOptions a = fixed_steps(dt, NULL, NULL);
    MrisphAdvanceReport report;
    report.size = sizeof report;
    if (mrisph_solver_advance(s, t, &a, &report)) {
        printf("  %s stopped at t = %.4g: %s\n", stem, report.time, mrisph_last_error_message());
        return 1;
    }
    return 0;
}

static void entry(Options *o, const char *case_name, const Run *r, const char *json,
                  double wall, int failed) {
    fprintf(o->summary, "%s\n    {\"case\": \"%s\", \"run\": \"%s\", \"finished\": %s, "
                        "\"wall_seconds\": %.3f, %s}",
            o->first_entry ? "" : ",", case_name, r->name, failed ? "false" : "true", wall, json);
    o->first_entry = 0;
    if (failed) o->failures++;
}

/* ---- channel flow ---------------------------------------------------------------------- */

static double poiseuille_u(double y, double t, double g, double nu) {
    double u = g / (2 * nu) * y * (1 - y);
    for (int k = 0; k < 200; ++k) {
        double m = 2 * k + 1;
        u -= 4 * g / (nu * PI * PI * PI * m * m * m) * sin(PI * y * m) * exp(-m * m * PI * PI * nu * t);
    }
    return u;
}

static void poiseuille_errors(const State *st, double t, double g, double nu, double *e_t,
                              double *e_steady, double *v_rms) {
    double e2 = 0, r2 = 0, s2 = 0, q2 = 0, v2 = 0, vol = 0;
    for (size_t i = 0; i < st->n; ++i) {
        if (!fluid(st, i)) continue;
        double w = st->d[i] * st->d[i], y = st->pos[2 * i + 1], u = st->vel[2 * i];
        double ref = poiseuille_u(y, t, g, nu), steady = g / (2 * nu) * y * (1 - y);
        e2 += w * (u - ref) * (u - ref), r2 += w * ref * ref;
        s2 += w * (u - steady) * (u - steady), q2 += w * steady * steady;
        v2 += w * st->vel[2 * i + 1] * st->vel[2 * i + 1], vol += w;
    }
    *e_t = sqrt(e2 / r2), *e_steady = sqrt(s2 / q2), *v_rms = sqrt(v2 / vol);
}

static void poiseuille(Options *o, const Run *r) {
    const double nu = 0.1, g = 0.8, d = 1.0 / (o->n ? o->n : 32);
    double t_end = o->t_end > 0 ? o->t_end : 0.8;
    char stem[64], json[1024] = "\"message\": \"no figures\"";
    snprintf(stem, sizeof stem, "poiseuille_%s", r->name);
    MrisphParticles *p = NULL;
    double dc = r->uniform ? d : 2 * d, start = now();
    if (check(mrisph_particles_create(&p), "particles_create")) return;
    int bad = 0;
    if (r->uniform)
        bad |= add_fluid(p, 1.0, 0.0, 1.0, d);
    else
        bad |= add_fluid(p, 1.0, 0.0, 0.25, d) | add_fluid(p, 1.0, 0.25, 0.75, dc) |
               add_fluid(p, 1.0, 0.75, 1.0, d);
    double t = (double)wall_layers(dc, d) * d;
    bad |= check(mrisph_particles_add_block(p, MRISPH_KIND_WALL, 0.0, -t, 1.0, 0.0, d), "walls");
    bad |= check(mrisph_particles_add_block(p, MRISPH_KIND_WALL, 0.0, 1.0, 1.0, 1.0 + t, d), "walls");
    bad |= check(mrisph_particles_set_periodic_axes(p, 1, 0, 0.0, 0.0, 1.0, 0.0), "periodic axes");
    MrisphSolver *s = bad ? NULL : make_solver(p, o, r->mode, nu, g, 0.0);
    mrisph_particles_destroy(p);
    if (!s) {
        o->failures++;
        return;
    }
    State st = {0};
    FILE *csv = curve_file(o, stem, "t,y,u,u_series");
    MrisphVtkSeries *vtk = series_for(o, stem);
    double times[3] = {0.05, 0.2, t_end}, e[3] = {0}, v_rms = 0, e_steady = 0;
    int failed = 0;
    size_t k = 0;
    for (; k < 3 && !failed; ++k) {
        failed = run_to(s, times[k] * 10.0, 0.125 * d * d / nu, stem);
        if (!failed) failed = read_state(s, &st);
        if (failed) break;
        double vr;
        poiseuille_errors(&st, times[k] * 10.0, g, nu, &e[k], &e_steady, &vr);
        v_rms = vr > v_rms ? vr : v_rms;
        for (size_t i = 0; csv && i < st.n; ++i)
            if (fluid(&st, i) && st.pos[2 * i] < d)
                fprintf(csv, "%g,%g,%g,%g\n", times[k], st.pos[2 * i + 1], st.vel[2 * i],
                        poiseuille_u(st.pos[2 * i + 1], times[k] * 10.0, g, nu));
        frame(o, vtk, s, stem);
    }
    if (st.n) pictures(o, stem, &st, 1.0);
    for (size_t j = k; j < 3; ++j) e[j] = NAN;
    if (!failed) {
        figure(o, stem, "velocity_rel_l2", fmax(e[0], fmax(e[1], e[2])));
        figure(o, stem, "steady_rel_l2", e_steady);
        figure(o, stem, "wall_normal_rms_over_u", v_rms);
    }
    printf("  %-24s rel L2 %.2e %.2e %.2e (t = 0.05, 0.2, %.2g H^2/nu), steady %.2e, v_rms/U %.2e\n",
           stem, e[0], e[1], e[2], t_end, e_steady, v_rms);
    snprintf(json, sizeof json,
             "\"times\": [0.05, 0.2, %g], \"velocity_rel_l2\": [%.4e, %.4e, %.4e], "
             "\"steady_rel_l2\": %.4e, \"wall_normal_rms_over_u\": %.4e",
             t_end, e[0], e[1], e[2], e_steady, v_rms);
    if (failed) snprintf(json, sizeof json, "\"message\": \"stopped on a refused step\"");
    entry(o, "poiseuille", r, json, now() - start, failed);
    close_curve(o, csv, stem);
    mrisph_vtk_series_destroy(vtk);
    mrisph_solver_destroy(s);
    free_state(&st);
}

/* Water at rest in an open tank: fluid [0, width) x [0, split) of spacing d_below and
 * [0, width) x [split, height) of spacing d_above, beside the walls of a tank whose inside is
 * [0, tank_width) x [0, tank_height), of spacing d_wall and deep enough for the coarser fluid;
 * water viscosity, gravity -g. NULL (counted as a failed run) when the set-up fails. */
static MrisphSolver *water_in_tank(Options *o, const Run *r, double width, double split, double height,
                                   double d_below, double d_above, double tank_width,
                                   double tank_height, double d_wall) {
    MrisphParticles *p = NULL;
    if (check(mrisph_particles_create(&p), "particles_create")) {
        o->failures++;
        return NULL;
    }
    double coarse = d_below > d_above ? d_below : d_above;
    int bad = add_fluid(p, width, 0.0, split, d_below) | add_fluid(p, width, split, height, d_above);
    bad |= check(mrisph_particles_add_tank_walls(p, 0.0, 0.0, tank_width, tank_height, d_wall,
                                                 wall_layers(coarse, d_wall)),
                 "tank walls");
    MrisphSolver *s = bad ? NULL : make_solver(p, o, r->mode, 1e-6, 0.0, -G);
    mrisph_particles_destroy(p);
    if (!s) o->failures++;
    return s;
}

/* ---- still tank ------------------------------------------------------------------------ */

static void tank(Options *o, const Run *r) {
    const double h = 1.0, dc = 1.0 / (o->n ? o->n / 2 : 20);
    double df = 0.5 * dc, d_top = r->uniform ? df : dc;
    double t_end = (o->t_end > 0 ? o->t_end : 20.0) * sqrt(h / G), start = now();
    char stem[64], json[1024] = "\"message\": \"no figures\"";
    snprintf(stem, sizeof stem, "tank_%s", r->name);
    MrisphSolver *s = water_in_tank(o, r, 2 * h, 0.5 * h, h, df, d_top, 2 * h, 1.5 * h, df);
    if (!s) return;
    State st = {0};
    MrisphVtkSeries *vtk = series_for(o, stem);
    int failed = hydrostatic(s, &st, h, 0.0, 1.0);
    double hs0 = 0;
    for (int pass = 0; pass < 2 && !failed; ++pass) {
        if (pass == 1) failed = run_to(s, t_end, 0.1 * sqrt(df / G), stem);
        if (!failed) failed = read_state(s, &st);
        if (failed) break;
        frame(o, vtk, s, stem);
        double hs = 0, e2 = 0, e2n = 0, r2 = 0, umax = 0;
        size_t ns = 0, outside = 0;
        for (size_t i = 0; i < st.n; ++i)
            if (fluid(&st, i) && st.surf[i]) hs += st.pos[2 * i + 1], ns++;
        if (!ns) {
            printf("  %s: no particle is flagged as free surface\n", stem);
            failed = 1;
            break;
        }
        hs /= (double)ns;
        for (size_t i = 0; i < st.n; ++i) {
            if (!fluid(&st, i)) continue;
            double w = st.d[i] * st.d[i], y = st.pos[2 * i + 1], x = st.pos[2 * i];
            double ref = RHO * G * (hs - y), nominal = RHO * G * (h - y);
            e2 += w * (st.p[i] - ref) * (st.p[i] - ref), e2n += w * (st.p[i] - nominal) * (st.p[i] - nominal);
            r2 += w * nominal * nominal;
            double sp = hypot(st.vel[2 * i], st.vel[2 * i + 1]);
            umax = sp > umax ? sp : umax;
            if (x < 0 || x > 2 * h || y < 0) outside++;
        }
        if (pass == 0) {
            hs0 = hs;
            continue;
        }
        pictures(o, stem, &st, RHO * G * h);
        printf("  %-24s p rel L2 %.2e (surface), %.2e (nominal H); |u|max/sqrt(gH) %.2e; surface "
               "%.5f m (drift %.2e); %zu flagged, %zu outside\n",
               stem, sqrt(e2 / r2), sqrt(e2n / r2), umax / sqrt(G * h), hs, (hs - hs0) / hs0, ns, outside);
        snprintf(json, sizeof json,
                 "\"pressure_rel_l2\": %.4e, \"pressure_rel_l2_nominal\": %.4e, "
                 "\"max_speed_over_sqrt_gh\": %.4e, \"surface_height\": %.6f, \"surface_drift\": %.4e, "
                 "\"flagged\": %zu, \"outside\": %zu",
                 sqrt(e2 / r2), sqrt(e2n / r2), umax / sqrt(G * h), hs, (hs - hs0) / hs0, ns, outside);
        figure(o, stem, "pressure_rel_l2", sqrt(e2 / r2));
        figure(o, stem, "max_speed_over_sqrt_gh", umax / sqrt(G * h));
        figure(o, stem, "surface_drift", fabs(hs - hs0) / hs0);
        figure(o, stem, "outside", (double)outside);
    }
    if (failed) snprintf(json, sizeof json, "\"message\": \"stopped\"");
    entry(o, "tank", r, json, now() - start, failed);
    mrisph_vtk_series_destroy(vtk);
    mrisph_solver_destroy(s);
    free_state(&st);
}

/* ---- the standing wave's elevation fit ---------------------------------------------------- */

/* Linear-theory angular frequency of sloshing mode m in a tank of width l and depth h. */
static double sloshing_frequency(int m, double l, double h) {
    double k = m * PI / l;
    return sqrt(G * k * tanh(k * h));
}

/* Least squares of eta = c0 + e^(-gamma t) (c1 cos wt + c2 sin wt) + c3 cos 2wt + c4 sin 2wt
 * + c5 cos w2 t + c6 sin w2 t (w2 = ratio w: the free second mode, ratio the linear ratio of its
 * frequency to the first mode's) over the finite samples; returns the sum of squared residuals
 * (HUGE_VAL when the normal equations are not positive definite or the residual is not a
 * number) and the coefficients in c. */
static double wave_least_squares(const double *ts, const double *eta, size_t m, double w,
                                 double gamma, double ratio, double c[7]) {
    double a[7][7] = {{0}}, b[7] = {0}, ee = 0;
    for (size_t i = 0; i < m; ++i) {
        if (!isfinite(eta[i])) continue;
        double t = ts[i], e = exp(-gamma * t), s1 = sin(w * t), c1 = cos(w * t);
        double col[7] = {1, e * c1, e * s1, c1 * c1 - s1 * s1, 2 * s1 * c1, cos(ratio * w * t),
                         sin(ratio * w * t)};
        for (int r = 0; r < 7; ++r) {
            b[r] += col[r] * eta[i];
            for (int q = 0; q <= r; ++q) a[r][q] += col[r] * col[q];
        }
        ee += eta[i] * eta[i];
    }
    /* Cholesky of the normal matrix (lower triangle), then the two triangular solves. */
    for (int j = 0; j < 7; ++j) {
        for (int k = 0; k < j; ++k) a[j][j] -= a[j][k] * a[j][k];
        if (!(a[j][j] > 0)) return HUGE_VAL;
        a[j][j] = sqrt(a[j][j]);
        for (int r = j + 1; r < 7; ++r) {
            for (int k = 0; k < j; ++k) a[r][j] -= a[r][k] * a[j][k];
            a[r][j] /= a[j][j];
        }
    }
    double y[7];
    for (int r = 0; r < 7; ++r) {
        y[r] = b[r];
        for (int k = 0; k < r; ++k) y[r] -= a[r][k] * y[k];
        y[r] /= a[r][r];
    }
    for (int r = 6; r >= 0; --r) {
        c[r] = y[r];
        for (int k = r + 1; k < 7; ++k) c[r] -= a[k][r] * c[k];
        c[r] /= a[r][r];
    }
    /* |eta - A c|^2 = |eta|^2 - c . (A^T eta); round-off can take it a little below 0. */
    double cb = 0;
    for (int r = 0; r < 7; ++r) cb += c[r] * b[r];
    if (isnan(ee - cb)) return HUGE_VAL;
    return ee - cb > 0 ? ee - cb : 0;
}

/* The decay rate in [0, 1] 1/s that minimises the residual at frequency w (golden section). */
static double wave_best_gamma(const double *ts, const double *eta, size_t m, double w, double ratio,
                              double *gamma) {
    const double r = 0.5 * (sqrt(5.0) - 1);
    double lo = 0, hi = 1, x1 = hi - r * (hi - lo), x2 = lo + r * (hi - lo), c[7];
    double f1 = wave_least_squares(ts, eta, m, w, x1, ratio, c);
    double f2 = wave_least_squares(ts, eta, m, w, x2, ratio, c);
    for (int k = 0; k < 30; ++k) {
        if (f1 <= f2) hi = x2, x2 = x1, f2 = f1, x1 = hi - r * (hi - lo), f1 = wave_least_squares(ts, eta, m, w, x1, ratio, c);
        else lo = x1, x1 = x2, f1 = f2, x2 = lo + r * (hi - lo), f2 = wave_least_squares(ts, eta, m, w, x2, ratio, c);
    }
    *gamma = f1 <= f2 ? x1 : x2;
    return f1 <= f2 ? f1 : f2;
}

/* Fits the elevation record (the model of wave_least_squares; mrisph::cases::wave::fit_elevation
 * is the same fit) for the tank of width l and depth h: the first mode's frequency within 10 %
 * of linear theory (a grid of 201, then golden section), the decay rate for each. Writes the
 * period, the first mode's amplitude, the free second mode's and the harmonic's amplitudes,
 * the residual's RMS and the decay rate into fit; returns 0, or 1 when the finite samples are
 * fewer than 20, span less than 1.5 linear periods (in one period the first and the second
 * mode cannot be told apart: their beat lasts 2.1) or leave a gap longer than an eighth of one,
 * when the best frequency lies at an end of the search range, or when no fit exists. */
static int fit_elevation(const double *ts, const double *eta, size_t m, double l, double h,
                         double fit[6]) {
    double w_lin = sloshing_frequency(1, l, h), period = 2 * PI / w_lin;
    double ratio = sloshing_frequency(2, l, h) / w_lin;
    size_t valid = 0;
    double first = NAN, last = NAN, gap = 0;
    for (size_t i = 0; i < m; ++i)
        if (isfinite(eta[i])) {
            if (valid && ts[i] - last > gap) gap = ts[i] - last;
            valid++, last = ts[i], first = isnan(first) ? ts[i] : first;
        }
    if (valid < 20 || !(last - first >= 1.5 * period) || gap > period / 8) return 1;
    double lo = 0.9 * w_lin, hi = 1.1 * w_lin, step = (hi - lo) / 200, best = HUGE_VAL, w0 = w_lin, gamma;
    for (int k = 0; k <= 200; ++k) {
        double w = lo + k * step, f = wave_best_gamma(ts, eta, m, w, ratio, &gamma);
        if (f < best) best = f, w0 = w;
    }
    if (!(best < HUGE_VAL)) return 1;
    const double r = 0.5 * (sqrt(5.0) - 1);
    double a = w0 - step > lo ? w0 - step : lo, b = w0 + step < hi ? w0 + step : hi;
    double x1 = b - r * (b - a), x2 = a + r * (b - a);
    double f1 = wave_best_gamma(ts, eta, m, x1, ratio, &gamma), f2 = wave_best_gamma(ts, eta, m, x2, ratio, &gamma);
    for (int k = 0; k < 40; ++k) {
        if (f1 <= f2) b = x2, x2 = x1, f2 = f1, x1 = b - r * (b - a), f1 = wave_best_gamma(ts, eta, m, x1, ratio, &gamma);
        else a = x1, x1 = x2, f1 = f2, x2 = a + r * (b - a), f2 = wave_best_gamma(ts, eta, m, x2, ratio, &gamma);
    }
    double w = f1 <= f2 ? x1 : x2, c[7];
    if (w - lo < step || hi - w < step) return 1;
    wave_best_gamma(ts, eta, m, w, ratio, &gamma);
    double sum = wave_least_squares(ts, eta, m, w, gamma, ratio, c);
    if (!(sum < HUGE_VAL)) return 1;
    fit[0] = 2 * PI / w, fit[1] = hypot(c[1], c[2]), fit[2] = hypot(c[5], c[6]), fit[3] = hypot(c[3], c[4]);
    fit[4] = sqrt(sum / (double)valid), fit[5] = gamma;
    return 0;
}

/* ---- standing wave --------------------------------------------------------------------- */

/* The elevation record of a wave run, sampled at the start and after every step. */
typedef struct {
    Options *o;
    const char *stem;
    State *st;
    FILE *csv;
    MrisphVtkSeries *vtk;
    double *ts, *eta, df, h, a, omega, period;
    size_t m, cap, next_vtk;
    int failed;
} WaveRecord;

/* One sample of the elevation at the left wall (the mean height of the flagged particles
 * within 1.5 d of it); nonzero stops the run (a failed read, or a full record). */
static int wave_sample(const MrisphSolver *s, void *user_data) {
    WaveRecord *w = user_data;
    double t = 0;
    if (w->m >= w->cap || check(mrisph_solver_time(s, &t), "time") || read_state(s, w->st)) {
        w->failed = 1;
        return 1;
    }
    const State *st = w->st;
    double sum = 0;
    size_t k = 0;
    for (size_t i = 0; i < st->n; ++i)
        if (fluid(st, i) && st->surf[i] && st->pos[2 * i] < 1.5 * w->df) sum += st->pos[2 * i + 1], k++;
    w->ts[w->m] = t, w->eta[w->m] = k ? sum / (double)k - w->h : NAN;
    if (w->csv) fprintf(w->csv, "%g,%g,%g\n", t, w->eta[w->m], w->a * cos(w->omega * t));
    w->m++;
    if (w->vtk && t >= (double)w->next_vtk * 0.05 * w->period) frame(w->o, w->vtk, s, w->stem), w->next_vtk++;
    return 0;
}

static void wave(Options *o, const Run *r) {
    const double l = 1.0, h = 0.5, a = o->wave_amplitude * l, df = 1.0 / (o->n ? o->n : 80);
    double dc = r->uniform ? df : 2 * df, start = now();
    double omega = sqrt(G * (PI / l) * tanh(PI * h / l)), period = 2 * PI / omega;
    double t_end = (o->t_end > 0 ? o->t_end : 4.0) * period, dt = 0.05 * sqrt(df / G);
    char stem[64], json[2048] = "\"message\": \"no figures\"";
    snprintf(stem, sizeof stem, "wave_%s", r->name);
    /* The columns are stretched to the initial surface through the solver's positions. */
    MrisphSolver *s = water_in_tank(o, r, l, h - l / 8, h, dc, df, l, h + 0.3 * l, df);
    if (!s) return;
    State st = {0};
    int failed = read_state(s, &st);
    for (size_t i = 0; !failed && i < st.n; ++i)
        if (fluid(&st, i)) st.pos[2 * i + 1] *= (h + a * cos(PI * st.pos[2 * i] / l)) / h;
    failed = failed || check(mrisph_solver_set_field(s, MRISPH_FIELD_POSITION, st.pos, 2 * st.n), "positions") ||
             hydrostatic(s, &st, h, a, l);
    FILE *csv = curve_file(o, stem, "t,eta,eta_linear");
    MrisphVtkSeries *vtk = series_for(o, stem);
    size_t cap = (size_t)(t_end / dt) + 8;
    double *ts = malloc(cap * sizeof(double)), *eta = malloc(cap * sizeof(double));
    WaveRecord w = {o, stem, &st, csv, vtk, ts, eta, df, h, a, omega, period, 0, cap, 0, 0};
    if (!ts || !eta) failed = 1;
    /* The start, then every step of dt to t_end (the last one shortened to land on it). */
    if (!failed) failed = wave_sample(s, &w);
    if (!failed) {
        MrisphAdvanceOptions steps = fixed_steps(dt, wave_sample, &w);
        MrisphAdvanceReport report;
        report.size = sizeof report;
        if (mrisph_solver_advance(s, t_end, &steps, &report)) {
            printf("  %s stopped at t = %.4g: %s\n", stem, report.time, mrisph_last_error_message());
            failed = 1;
        }
        failed |= w.failed;
    }
    size_t m = w.m;
    /* Down-crossings of the mean give the periods; half the range within each, the amplitude. */
    double mean = 0, cross[16], amp[16];
    size_t nc = 0, valid = 0;
    for (size_t i = 0; i < m; ++i)
        if (isfinite(eta[i])) mean += eta[i], valid++;
    mean /= valid ? (double)valid : 1.0;
    for (size_t i = 1; i < m && nc < 16; ++i) {
        double x0 = eta[i - 1] - mean, x1 = eta[i] - mean;
        if (x0 > 0 && x1 <= 0) cross[nc++] = ts[i - 1] + (ts[i] - ts[i - 1]) * x0 / (x0 - x1);
    }
    char periods[256] = "", amps[256] = "";
    for (size_t c = 0; c + 1 < nc; ++c) {
        double lo = 1e30, hi = -1e30;
        for (size_t i = 0; i < m; ++i)
            if (ts[i] >= cross[c] && ts[i] < cross[c + 1] && isfinite(eta[i]))
                lo = eta[i] < lo ? eta[i] : lo, hi = eta[i] > hi ? eta[i] : hi;
        amp[c] = 0.5 * (hi - lo);
        snprintf(periods + strlen(periods), sizeof periods - strlen(periods), "%s%.5f", c ? ", " : "",
                 (cross[c + 1] - cross[c]) / period);
        snprintf(amps + strlen(amps), sizeof amps - strlen(amps), "%s%.5f", c ? ", " : "", amp[c] / a);
    }
    double ratio = nc >= 4 ? amp[2] / amp[0] : NAN, fit[6] = {NAN, NAN, NAN, NAN, NAN, NAN};
    int fitted = !fit_elevation(ts, eta, m, l, h, fit);
    /* A record that is no standing wave (a run that went wrong) still gets a fit, with a
     * residual of the order of A; above 0.1 A it is reported as no standing wave. */
    int standing = fitted && fit[4] <= 0.1 * a;
    char fitted_text[256];
    if (fitted)
        snprintf(fitted_text, sizeof fitted_text,
                 "%s %.4f (amplitude / A %.3f, decay rate %.4f 1/s, free second mode %.1e m, "
                 "harmonic %.1e m, residual %.1e m = %.3f A)",
                 standing ? "fitted period / linear" : "no standing wave: fitted period / linear",
                 fit[0] / period, fit[1] / a, fit[5], fit[2], fit[3], fit[4], fit[4] / a);
    else
        snprintf(fitted_text, sizeof fitted_text, "no fitted period (record too short or sparse, "
                                                  "or no first mode within 10 %% of linear theory)");
    if (st.n) pictures(o, stem, &st, RHO * G * (h + a));
    printf("  %-24s %s; down-crossing intervals / linear [%s], amplitudes / A [%s], third / first %.3f\n",
           stem, fitted_text, periods, amps, ratio);
    snprintf(json, sizeof json,
             "\"amplitude\": %.4f, \"linear_period\": %.6f, \"standing_wave\": %s, "
             "\"fitted_period_ratio\": %.5f, \"fitted_amplitude_over_a\": %.4f, "
             "\"decay_rate\": %.5f, \"second_mode_amplitude\": %.3e, \"harmonic_amplitude\": %.3e, "
             "\"fit_residual_rms\": %.3e, \"period_ratios\": [%s], \"amplitude_over_a\": [%s], "
             "\"third_over_first\": %.4f",
             a, period, standing ? "true" : "false", fitted ? fit[0] / period : -1.0,
             fitted ? fit[1] / a : -1.0, fitted ? fit[5] : -1.0, fitted ? fit[2] : -1.0,
             fitted ? fit[3] : -1.0, fitted ? fit[4] : -1.0, periods, amps, isfinite(ratio) ? ratio : -1.0);
    entry(o, "wave", r, json, now() - start, failed);
    if (!failed && fitted) {
        figure(o, stem, "fitted_period_error", fabs(fit[0] / period - 1));
        figure(o, stem, "fit_residual_over_a", fit[4] / a);
    }
    if (!failed && isfinite(ratio)) figure(o, stem, "third_over_first", ratio);
    close_curve(o, csv, stem);
    free(ts), free(eta);
    mrisph_vtk_series_destroy(vtk);
    mrisph_solver_destroy(s);
    free_state(&st);
}

/* ---- dam break ------------------------------------------------------------------------- */

static const double KO[9][2] = {{0, 1.0},       {0.381, 1.111}, {0.769, 1.252},
                                {1.153, 1.505}, {1.537, 1.892}, {1.935, 2.241},
                                {2.323, 2.615}, {2.719, 3.003}, {3.096, 3.624}};
static const double MM[5][2] = {{0.832, 1.217}, {1.219, 1.474}, {1.997, 2.292},
                                {2.547, 2.995}, {3.345, 4.134}};

/* The front of the fluid connected to the column along the floor, as mrisph::cases::dam_break::front
 * (the tests' and mrisph-bench's): the fluid particles with centres below 2 d, in order of x from
 * the left wall; a gap between neighbouring centres wider than 2 max(d_i, d_j) ends it (what lies
 * beyond is spray); the front is the last particle's centre plus d/2. */
static int by_x(const void *a, const void *b) {
    double xa = ((const double *)a)[0], xb = ((const double *)b)[0];
    return (xa > xb) - (xa < xb);
}

static double front(const State *st) {
    double *floor = malloc(2 * st->n * sizeof(double)), x = NAN;
    size_t m = 0;
    if (!floor) return NAN;
    for (size_t i = 0; i < st->n; ++i)
        if (fluid(st, i) && st->pos[2 * i + 1] < 2 * st->d[i]) floor[2 * m] = st->pos[2 * i], floor[2 * m + 1] = st->d[i], m++;
    qsort(floor, m, 2 * sizeof(double), by_x);
    if (m) x = floor[0] + 0.5 * floor[1];
    for (size_t k = 1; k < m; ++k) {
        double gap = floor[2 * k] - floor[2 * k - 2], d = floor[2 * k + 1] > floor[2 * k - 1] ? floor[2 * k + 1] : floor[2 * k - 1];
        if (gap > 2 * d) break;
        x = floor[2 * k] + 0.5 * floor[2 * k + 1];
    }
    free(floor);
    return x;
}

/* What a dam-break run samples after every step. */
typedef struct {
    Options *o;
    const char *stem;
    State *st;
    FILE *csv;
    MrisphVtkSeries *vtk;
    double a, df, unit, next, worst_ko, worst_mm, last_z, last_t, p_peak, top;
    size_t ko, mm, above, spilled, through_shown;
    /* Per fluid particle: 0 never above the walls' top, 1 above it once, 2 left the tank
     * without having been above it, 3 left after having been above it. */
    unsigned char *exit_route;
    int failed;
} DamRecord;

/* The front, the probe, the highest fluid, the fluid above the walls and outside the tank
 * (and where it left), after a step; nonzero stops the run (a failed read). */
static int dam_sample(const MrisphSolver *s, void *user_data) {
    DamRecord *d = user_data;
    State *st = d->st;
    const double a = d->a;
    double t = 0;
    if (check(mrisph_solver_time(s, &t), "time") || read_state(s, st)) {
        d->failed = 1;
        return 1;
    }
    if (!d->exit_route && !(d->exit_route = calloc(st->n, 1))) {
        fprintf(stderr, "wall_cases: out of memory for %zu particles\n", st->n);
        d->failed = 1;
        return 1;
    }
    double z = front(st) / a, T = t / d->unit, probe = 0;
    size_t k = 0;
    for (size_t i = 0; i < st->n; ++i)
        if (fluid(st, i) && hypot(st->pos[2 * i] - 4 * a, st->pos[2 * i + 1] - 0.2 * a) < 1.5 * st->d[i] + 0.5 * d->df)
            probe += st->p[i], k++;
    probe = k ? probe / (double)k / (RHO * G * a) : 0;
    d->p_peak = probe > d->p_peak ? probe : d->p_peak;
    /* The highest fluid, and at the latest state the fluid above the walls' top (3a) and
     * the fluid outside the tank (beyond its side walls or under its floor). */
    d->above = d->spilled = 0;
    for (size_t i = 0; i < st->n; ++i) {
        if (!fluid(st, i)) continue;
        double xi = st->pos[2 * i], yi = st->pos[2 * i + 1];
        int out = xi < 0 || xi > 4 * a || yi < 0;
        d->top = yi > d->top ? yi : d->top;
        d->above += yi > 3 * a;
        d->spilled += out;
        /* Where each particle first left the tank: over the walls' top (it had been above
         * them) or through a wall (never above them). */
        if (yi > 3 * a && d->exit_route[i] == 0) d->exit_route[i] = 1;
        if (out && d->exit_route[i] < 2) {
            d->exit_route[i] += 2;
            if (d->exit_route[i] == 2 && d->through_shown++ < 10)
                printf("  %s: fluid particle %zu left the tank through a wall at T = %.3f, "
                       "at (%.4f, %.4f) a\n", d->stem, i, T, xi / a, yi / a);
        }
    }
    /* Signed relative differences at the experiments' times within 0.5 <= T <= 3. */
    for (; d->ko < 9 && KO[d->ko][0] <= T; ++d->ko) {
        double zi = d->last_z + (z - d->last_z) * (KO[d->ko][0] - d->last_t) / (T - d->last_t), rel = zi / KO[d->ko][1] - 1;
        if (KO[d->ko][0] >= 0.5 && KO[d->ko][0] <= 3 && fabs(rel) > fabs(d->worst_ko)) d->worst_ko = rel;
    }
    for (; d->mm < 5 && MM[d->mm][0] <= T; ++d->mm) {
        double zi = d->last_z + (z - d->last_z) * (MM[d->mm][0] - d->last_t) / (T - d->last_t), rel = zi / MM[d->mm][1] - 1;
        if (MM[d->mm][0] >= 0.5 && MM[d->mm][0] <= 3 && fabs(rel) > fabs(d->worst_mm)) d->worst_mm = rel;
    }
    d->last_z = z, d->last_t = T;
    if (d->csv) fprintf(d->csv, "%.5f,%.5f,%.5f\n", T, z, probe);
    if (T >= d->next) {
        frame(d->o, d->vtk, s, d->stem);
        d->next += 0.25;
    }
    return 0;
}

static void dam(Options *o, const Run *r) {
    const double a = 1.0, dc = 1.0 / (o->n ? o->n / 2 : 20);
    double df = 0.5 * dc, d_top = r->uniform ? df : dc, unit = sqrt(a / (2 * G));
    double t_end = (o->t_end > 0 ? o->t_end : 8.0), start = now();
    char stem[64], json[2048] = "\"message\": \"no figures\"";
    snprintf(stem, sizeof stem, "dam_%s", r->name);
    MrisphSolver *s = water_in_tank(o, r, a, 0.5 * a, 2 * a, df, d_top, 4 * a, 3 * a, df);
    if (!s) return;
    State st = {0};
    /* The tip of the run-up jet rises far above the open tank's 3a walls (to about 15a, the
     * thin sheet the impact throws up: docs/walls.md), and a few particles fall outside it. */
    int failed = check(mrisph_solver_set_parameter(s, MRISPH_PARAM_DOMAIN_MARGIN, 5.0), "margin") ||
                 hydrostatic(s, &st, 2 * a, 0.0, 1.0);
    FILE *csv = curve_file(o, stem, "T,Z_over_a,p_probe_over_rho_g_a");
    MrisphVtkSeries *vtk = series_for(o, stem);
    DamRecord d = {o, stem, &st, csv, vtk, a, df, unit, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, NULL, 0};
    MrisphAdvanceReport report;
    report.size = sizeof report;
    report.time = 0, report.steps = report.retries = 0;
    if (!failed) {
        /* The library's stepping policy, its defaults: the suggested step at CFL 0.2 before
         * every step; a step the CFL guard refuses (speeds change fast at the impact) retried
         * with half the step, up to three times; a suggested step below 1e-3 of the first ends
         * the run as blown up (the fastest water moves about 15 m/s, the run-up jet's tip: a
         * step a thousand times smaller means a particle hundreds of times faster, and the run
         * would crawl on for hours). The last step lands on T = t_end. */
        MrisphAdvanceOptions steps;
        steps.size = sizeof steps;
        mrisph_advance_options_default(&steps);
        steps.on_step = dam_sample, steps.user_data = &d;
        if (mrisph_solver_advance(s, t_end * unit, &steps, &report)) {
            printf("  %s stopped at T = %.3f: %s\n", stem, report.time / unit, mrisph_last_error_message());
            failed = 1;
        } else if (report.stop == MRISPH_STOP_BLOWN_UP) {
            printf("  %s stopped at T = %.3f: the suggested time step fell to %.3g s, 1e-3 of the "
                   "first (%.3g s): the flow has blown up\n",
                   stem, report.time / unit, report.suggested_dt, report.reference_dt);
            failed = 1;
        }
        failed |= d.failed;
    }
    double t = report.time;
    /* The fluid outside the tank at the end, by where it first left it. */
    size_t over_top = 0, through = 0;
    for (size_t i = 0; d.exit_route && i < st.n; ++i)
        if (fluid(&st, i) && (st.pos[2 * i] < 0 || st.pos[2 * i] > 4 * a || st.pos[2 * i + 1] < 0))
            over_top += d.exit_route[i] == 3, through += d.exit_route[i] == 2;
    free(d.exit_route);
    if (st.n) pictures(o, stem, &st, 2 * RHO * G * a);
    printf("  %-24s reached T = %.3f in %llu steps (%llu halved); worst front difference (0.5 <= T <= 3): "
           "%+.1f %% against Koshizuka-Oka, %+.1f %% against Martin-Moyce; probe peak %.2f rho g a; "
           "highest fluid %.2f a; at the end %zu particles above the walls, %zu outside the tank "
           "(%zu over the walls' top, %zu through a wall)\n",
           stem, t / unit, (unsigned long long)report.steps, (unsigned long long)report.retries,
           100 * d.worst_ko, 100 * d.worst_mm, d.p_peak, d.top / a, d.above, d.spilled, over_top, through);
    snprintf(json, sizeof json,
             "\"reached_T\": %.4f, \"steps\": %llu, \"halved_steps\": %llu, "
             "\"worst_front_vs_koshizuka_oka\": %.4f, \"worst_front_vs_martin_moyce\": %.4f, "
             "\"probe_peak_over_rho_g_a\": %.4f, \"highest_fluid_over_a\": %.4f, "
             "\"particles_above_walls\": %zu, \"particles_outside_tank\": %zu, "
             "\"outside_over_wall_top\": %zu, \"outside_through_wall\": %zu",
             t / unit, (unsigned long long)report.steps, (unsigned long long)report.retries, d.worst_ko,
             d.worst_mm, d.p_peak, d.top / a, d.above, d.spilled, over_top, through);
    figure(o, stem, "reached_T", t / unit);
    if (!failed) {
        figure(o, stem, "front_vs_koshizuka_oka", fabs(d.worst_ko));
        figure(o, stem, "front_vs_martin_moyce", fabs(d.worst_mm));
        figure(o, stem, "outside_through_wall", (double)through);
    }
    entry(o, "dam", r, json, now() - start, failed);
    close_curve(o, csv, stem);
    mrisph_vtk_series_destroy(vtk);
    mrisph_solver_destroy(s);
    free_state(&st);
}

/* Whether a run is in the comma-separated list: all, uniform, mr (every MR run) or names. */
static int selected(const char *list, const Run *r) {
    char buf[256];
    snprintf(buf, sizeof buf, "%s", list);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        if (!strcmp(tok, "all") || !strcmp(tok, r->name)) return 1;
        if (!strcmp(tok, "mr") && !r->uniform) return 1;
    }
    return 0;
}

int main(int argc, char **argv) {
    Options o = {"output/wall_cases", 2, 0.0, 0.02, 0, NULL, 1, 0, 0, 0, 0, 0, {0}, {0}, {{{0}, 0, 0, 0}}};
    const char *which = "all", *runs = "all";
    for (int i = 1; i < argc; ++i) {
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(argv[i], "--case") && v) which = v, ++i;
        else if (!strcmp(argv[i], "--runs") && v) runs = v, ++i;
        else if (!strcmp(argv[i], "--n") && v) o.n = atoi(v), ++i;
        else if (!strcmp(argv[i], "--t-end") && v) o.t_end = atof(v), ++i;
        else if (!strcmp(argv[i], "--threads") && v) o.threads = (size_t)atoi(v), ++i;
        else if (!strcmp(argv[i], "--wave-amplitude") && v) o.wave_amplitude = atof(v), ++i;
        else if (!strcmp(argv[i], "--out") && v) o.out = v, ++i;
        else if (!strcmp(argv[i], "--set") && v && o.n_sets < 16 &&
                 sscanf(v, "%d=%lf", &o.set_codes[o.n_sets], &o.set_values[o.n_sets]) == 2)
            o.n_sets++, ++i;
        else if (!strcmp(argv[i], "--check") && v && o.n_checks < 16) {
            Check *c = &o.checks[o.n_checks];
            const char *op = strstr(v, "<=") ? strstr(v, "<=") : strstr(v, ">=");
            char *end = NULL;
            if (!op || op == v || (size_t)(op - v) >= sizeof c->name) {
                fprintf(stderr, "wall_cases: --check %s: expected NAME<=BOUND or NAME>=BOUND\n", v);
                return 2;
            }
            memcpy(c->name, v, (size_t)(op - v));
            c->name[op - v] = 0;
            c->at_most = op[0] == '<';
            c->bound = strtod(op + 2, &end);
            if (end == op + 2 || *end) {
                fprintf(stderr, "wall_cases: --check %s: the bound is not a number\n", v);
                return 2;
            }
            o.n_checks++, ++i;
        } else {
            fprintf(stderr, "wall_cases: unknown or incomplete option %s (see the file's header)\n", argv[i]);
            return 2;
        }
    }
    if (o.n < 0 || (o.n && o.n % 8) || o.threads < 1) {
        fprintf(stderr, "wall_cases: --n must be a positive multiple of 8 and --threads >= 1\n");
        return 2;
    }
    if (!(o.wave_amplitude > 0 && o.wave_amplitude <= 0.05)) {
        fprintf(stderr, "wall_cases: --wave-amplitude must be in (0, 0.05] (a fraction of L)\n");
        return 2;
    }
    char path[512];
    if (mkdir(o.out, 0777) && errno != EEXIST) {
        fprintf(stderr, "wall_cases: cannot create %s: %s\n", o.out, strerror(errno));
        return 2;
    }
    snprintf(path, sizeof path, "%s/summary.json", o.out);
    o.summary = fopen(path, "w");
    if (!o.summary) {
        fprintf(stderr, "wall_cases: cannot write %s\n", path);
        return 2;
    }
    fprintf(o.summary, "{\"runs\": [");
    void (*cases[4])(Options *, const Run *) = {poiseuille, tank, wave, dam};
    const char *names[4] = {"poiseuille", "tank", "wave", "dam"};
    int any = 0;
    for (int c = 0; c < 4; ++c) {
        if (strcmp(which, "all") && strcmp(which, names[c])) continue;
        any = 1;
        printf("%s\n", names[c]);
        for (int k = 0; k < 4; ++k) {
            if (!selected(runs, &RUNS[k])) continue;
            cases[c](&o, &RUNS[k]);
            fflush(stdout);
        }
    }
    fprintf(o.summary, "\n]}\n");
    int summary_bad = ferror(o.summary);
    summary_bad |= fclose(o.summary) != 0;
    if (summary_bad) {
        fprintf(stderr, "wall_cases: writing %s failed\n", path);
        o.output_errors++;
    }
    if (!any) {
        fprintf(stderr, "wall_cases: unknown case %s\n", which);
        return 2;
    }
    for (size_t k = 0; k < o.n_checks; ++k)
        if (!o.checks[k].seen) {
            printf("check %s: no run gave this figure: FAILED\n", o.checks[k].name);
            o.check_failures++;
        }
    if (o.output_errors) printf("%d output file(s) could not be written\n", o.output_errors);
    if (o.check_failures) printf("%d check(s) failed\n", o.check_failures);
    return o.failures || o.output_errors || o.check_failures ? 1 : 0;
}
