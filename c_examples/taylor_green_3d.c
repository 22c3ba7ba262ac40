/*
 * The Taylor-Green vortex extruded along z, through the 3-D C ABI: a fluid-only box periodic
 * along all three axes,
 *
 *   u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y), w = 0,
 *   b = -8 pi^2 nu,
 *
 * on [0, 1)^2 x [0, Lz) with one spacing d = 1/N and Lz = NZ d (the flow does not depend on z,
 * so the box need only be deep enough for the kernel: NZ = 8 at the default smoothing ratio
 * 1.3; with NZ = 6 or 7 the neighbour search's cells span the whole depth and the run's PPE
 * solve diverges in the first steps, with every PPE solver). rho0 = 1000, U = 1. The kinetic
 * energy decays as exp(-16 pi^2 nu t) and w stays 0.
 *
 * Usage: taylor_green_3d [options]
 *   --n N            particles per unit length (default 20: d = 0.05)
 *   --nz NZ          layers along z (default 8)
 *   --nu NU          kinematic viscosity (default 1e-2: Re = 100, so that the decay shows)
 *   --steps K        fixed steps of 0.15 d / U (default 10)
 *   --threads T      worker threads (default 2; 0: every core)
 *   --mode M         fixed, variable or hybrid (default hybrid)
 *   --ppe NAME       PPE solver: amg (the library's default), jacobi or lu
 *   --out DIR        folder for the checkpoint round trip (default .)
 *   --check          fail (exit 1) unless max |w| <= 1e-3 U, E_k / E_k,exact is within
 *                    --energy-bound of 1 and the checkpoint round trip is bitwise
 *   --energy-bound B the bound of --check on |E_k / E_k,exact - 1| (default 1.5e-2: measured
 *                    1.08e-2 with the defaults, 3,200 particles, t = 0.075 s, exact decay 0.888)
 *
 * The round trip: after the steps the solver is saved, loaded back with
 * mrisph_solver_load_dim(path, 3) and every field compared bit for bit; one more step of both
 * must agree bit for bit too; loading the file as 2-D must fail with MRISPH_ERROR_CHECKPOINT.
 * Exit status: 0 on success, 1 when a check fails, 2 on a usage or library error.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrisph.h"

static const double PI = 3.14159265358979323846;
static const double RHO0 = 1000.0, U0 = 1.0;

#define CHECK(call)                                                                      \
    do {                                                                                 \
        int status_ = (call);                                                            \
        if (status_ != MRISPH_OK) {                                                      \
            fprintf(stderr, "%s failed: %s (%s)\n", #call, mrisph_last_error_message(),     \
                    mrisph_status_name(status_));                                        \
            return 2;                                                                    \
        }                                                                                \
    } while (0)

/* Kinetic energy sum d^3 |u|^2 / 2 (the common factor rho0 left out) of the state, and of the
 * exact solution at time t on the same positions; the largest |w|. */
static void energies(size_t n, const double *pos, const double *vel, double d, double nu,
                     double t, double *ek, double *ek_exact, double *w_max) {
    double e = U0 * exp(-8.0 * PI * PI * nu * t), v = d * d * d;
    *ek = 0, *ek_exact = 0, *w_max = 0;
    for (size_t i = 0; i < n; ++i) {
        const double *x = pos + 3 * i, *u = vel + 3 * i;
        double ue = -e * cos(2 * PI * x[0]) * sin(2 * PI * x[1]);
        double ve = e * sin(2 * PI * x[0]) * cos(2 * PI * x[1]);
        *ek += 0.5 * v * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        *ek_exact += 0.5 * v * (ue * ue + ve * ve);
        if (fabs(u[2]) > *w_max) *w_max = fabs(u[2]);
    }
}

/* *same: 1 when the field `field` of a and b is bitwise the same. Returns 0, or 2 on a
 * library error. */
static int same_field(const MrisphSolver *a, const MrisphSolver *b, int field, int *same) {
    size_t la = 0, lb = 0;
    CHECK(mrisph_solver_field_len(a, field, &la));
    CHECK(mrisph_solver_field_len(b, field, &lb));
    *same = la == lb;
    if (!*same || la == 0) return 0;
    double *x = malloc(la * sizeof(double)), *y = malloc(la * sizeof(double));
    if (!x || !y) return 2;
    CHECK(mrisph_solver_get_field(a, field, x, la));
    CHECK(mrisph_solver_get_field(b, field, y, lb));
    *same = memcmp(x, y, la * sizeof(double)) == 0;
    free(x);
    free(y);
    return 0;
}

/* Every field of a and b bitwise the same, and the same time: *same 1; the first field that
 * differs is named on stderr. */
static int same_state(const MrisphSolver *a, const MrisphSolver *b, const char *when, int *same) {
    static const int fields[] = {MRISPH_FIELD_POSITION, MRISPH_FIELD_VELOCITY, MRISPH_FIELD_PRESSURE,
                                 MRISPH_FIELD_DENSITY, MRISPH_FIELD_SPACING, MRISPH_FIELD_SMOOTHING_LENGTH,
                                 MRISPH_FIELD_KIND, MRISPH_FIELD_FREE_SURFACE};
    static const char *names[] = {"position", "velocity", "pressure", "density", "spacing",
                                  "smoothing length", "kind", "free surface"};
    double ta = 0, tb = 0;
    CHECK(mrisph_solver_time(a, &ta));
    CHECK(mrisph_solver_time(b, &tb));
    *same = memcmp(&ta, &tb, sizeof ta) == 0;
    if (!*same) fprintf(stderr, "%s: the times differ (%.17g, %.17g)\n", when, ta, tb);
    for (size_t k = 0; *same && k < sizeof fields / sizeof fields[0]; ++k) {
        int status = same_field(a, b, fields[k], same);
        if (status) return status;
        if (!*same) fprintf(stderr, "%s: the %s fields differ\n", when, names[k]);
    }
    return 0;
}

/* Saves s, loads it back as 3-D, compares, steps both once and compares again; the file
 * loaded as 2-D must be refused. *ok 1 when all of that holds. */
static int round_trip(MrisphSolver *s, const char *dir, double dt, int *ok) {
    char path[4096];
    snprintf(path, sizeof path, "%s/taylor_green_3d.ckpt", dir);
    CHECK(mrisph_solver_save(s, path));
    /* `wrong` starts non-NULL: the refused load must set it to NULL (it is never used). */
    MrisphSolver *loaded = NULL, *wrong = (MrisphSolver *)&loaded;
    CHECK(mrisph_solver_load_dim(path, 3, &loaded));
    int dim = 0, same = 0, status;
    CHECK(mrisph_solver_dim(loaded, &dim));
    *ok = dim == 3;
    if (!*ok) fprintf(stderr, "the loaded solver is %d-D\n", dim);
    if ((status = same_state(s, loaded, "after the load", &same)) != 0) return status;
    *ok &= same;
    CHECK(mrisph_solver_step(s, dt));
    CHECK(mrisph_solver_step(loaded, dt));
    if ((status = same_state(s, loaded, "one step after the load", &same)) != 0) return status;
    *ok &= same;
    mrisph_solver_destroy(loaded);
    status = mrisph_solver_load_dim(path, 2, &wrong);
    const char *message = mrisph_last_error_message();
    int refused = status == MRISPH_ERROR_CHECKPOINT && wrong == NULL && strstr(message, "3-D") != NULL;
    printf("checkpoint round trip: fields %s after the load and after one more step; loaded as 2-D: %s (%s)\n",
           *ok ? "bitwise equal" : "DIFFER", mrisph_status_name(status), message);
    if (!refused) fprintf(stderr, "loading the 3-D checkpoint as 2-D was not refused as it should be\n");
    *ok &= refused;
    remove(path);
    return 0;
}

static void usage(const char *prog) {
    fprintf(stderr,
            "usage: %s [--n N] [--nz NZ] [--nu NU] [--steps K] [--threads T] [--ppe amg|jacobi|lu]\n"
            "          [--mode fixed|variable|hybrid] [--out DIR] [--check] [--energy-bound B]\n",
            prog);
}

int main(int argc, char **argv) {
    long n_side = 20, nz = 8, steps = 10, threads = 2;
    double nu = 1e-2, energy_bound = 1.5e-2;
    int check = 0, mode = MRISPH_MR_HYBRID, ppe = -1;
    const char *out = ".";
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        if (!strcmp(a, "--check")) {
            check = 1;
            continue;
        }
        if (i + 1 >= argc) {
            usage(argv[0]);
            return 2;
        }
        const char *v = argv[++i];
        if (!strcmp(a, "--n")) n_side = atol(v);
        else if (!strcmp(a, "--nz")) nz = atol(v);
        else if (!strcmp(a, "--nu")) nu = atof(v);
        else if (!strcmp(a, "--steps")) steps = atol(v);
        else if (!strcmp(a, "--threads")) threads = atol(v);
        else if (!strcmp(a, "--out")) out = v;
        else if (!strcmp(a, "--energy-bound")) energy_bound = atof(v);
        else if (!strcmp(a, "--ppe")) {
            if (!strcmp(v, "amg")) ppe = MRISPH_PPE_BICGSTAB_AMG;
            else if (!strcmp(v, "jacobi")) ppe = MRISPH_PPE_BICGSTAB_JACOBI;
            else if (!strcmp(v, "lu")) ppe = MRISPH_PPE_SPARSE_LU;
            else {
                usage(argv[0]);
                return 2;
            }
        } else if (!strcmp(a, "--mode")) {
            if (!strcmp(v, "fixed")) mode = MRISPH_MR_FIXED;
            else if (!strcmp(v, "variable")) mode = MRISPH_MR_VARIABLE;
            else if (!strcmp(v, "hybrid")) mode = MRISPH_MR_HYBRID;
            else {
                usage(argv[0]);
                return 2;
            }
        } else {
            usage(argv[0]);
            return 2;
        }
    }
    if (n_side < 1 || nz < 1 || steps < 1 || threads < 0 || !(nu >= 0) || !(energy_bound > 0)) {
        usage(argv[0]);
        return 2;
    }
    CHECK(mrisph_check_abi(MRISPH_ABI_VERSION));
    const double d = 1.0 / (double)n_side, lz = (double)nz * d, dt = 0.15 * d / U0;

    /* The set: a fluid box, periodic along x, y and z. */
    MrisphParticles *p = NULL;
    CHECK(mrisph_particles_create_dim(3, &p));
    CHECK(mrisph_particles_add_block_3d(p, MRISPH_KIND_FLUID, 0.0, 0.0, 0.0, 1.0, 1.0, lz, d));
    CHECK(mrisph_particles_set_periodic_3d(p, 0.0, 0.0, 0.0, 1.0, 1.0, lz));
    CHECK(mrisph_particles_set_threads(p, (size_t)threads));
    size_t n = 0;
    CHECK(mrisph_particles_len(p, &n));
    double *pos = malloc(3 * n * sizeof(double)), *vel = malloc(3 * n * sizeof(double));
    if (!pos || !vel) return 2;
    CHECK(mrisph_particles_get_positions(p, pos, 3 * n));
    MrisphSolver *s = NULL;
    CHECK(mrisph_solver_create(p, &s));
    mrisph_particles_destroy(p);
    int dim = 0;
    CHECK(mrisph_solver_dim(s, &dim));
    if (dim != 3) {
        fprintf(stderr, "the solver is %d-D\n", dim);
        return 1;
    }
    CHECK(mrisph_solver_set_mr_mode(s, mode));
    CHECK(mrisph_solver_set_parameter(s, MRISPH_PARAM_DENSITY, RHO0));
    CHECK(mrisph_solver_set_parameter(s, MRISPH_PARAM_VISCOSITY, nu));
    if (ppe >= 0) CHECK(mrisph_solver_set_int_parameter(s, MRISPH_PARAM_PPE_SOLVER, ppe));
    for (size_t i = 0; i < n; ++i) {
        const double x = pos[3 * i], y = pos[3 * i + 1];
        vel[3 * i] = -U0 * cos(2 * PI * x) * sin(2 * PI * y);
        vel[3 * i + 1] = U0 * sin(2 * PI * x) * cos(2 * PI * y);
        vel[3 * i + 2] = 0.0;
    }
    CHECK(mrisph_solver_set_field(s, MRISPH_FIELD_VELOCITY, vel, 3 * n));

    MrisphAdvanceOptions options;
    options.size = sizeof options;
    CHECK(mrisph_advance_options_default(&options));
    options.fixed_dt = dt;
    options.max_retries = 0;
    MrisphAdvanceReport report;
    report.size = sizeof report;
    printf("3-D Taylor-Green: %zu particles (%ld x %ld x %ld, d = %g), nu = %g, %ld steps of %g s\n", n,
           n_side, n_side, nz, d, nu, steps, dt);
    CHECK(mrisph_solver_advance(s, (double)steps * dt, &options, &report));
    if (report.stop != MRISPH_STOP_REACHED_END || report.steps != (uint64_t)steps) {
        fprintf(stderr, "the run stopped after %llu steps (stop %d)\n", (unsigned long long)report.steps,
                report.stop);
        return 1;
    }
    double t = 0, ek, ek_exact, w_max;
    CHECK(mrisph_solver_time(s, &t));
    CHECK(mrisph_solver_get_field(s, MRISPH_FIELD_POSITION, pos, 3 * n));
    CHECK(mrisph_solver_get_field(s, MRISPH_FIELD_VELOCITY, vel, 3 * n));
    energies(n, pos, vel, d, nu, t, &ek, &ek_exact, &w_max);
    MrisphStats stats;
    stats.size = sizeof stats;
    CHECK(mrisph_solver_get_stats(s, &stats));
    double decay = exp(-16.0 * PI * PI * nu * t);
    printf("t = %.6f s: E_k / E_k,exact = %.6f (exact decay %.6f), |E_k / E_k,exact - 1| = %.3e, "
           "max |w| / U = %.3e, mean PPE iterations %.1f, %.3f s per step\n",
           t, ek / ek_exact, decay, fabs(ek / ek_exact - 1.0), w_max / U0,
           (double)stats.total_ppe_iterations / (double)stats.steps,
           (stats.time_prediction + stats.time_correction + stats.time_shifting) / (double)stats.steps);

    int ok = 1, trip = 0, status = round_trip(s, out, dt, &trip);
    if (status) return status;
    if (check) {
        if (!(w_max <= 1e-3 * U0)) {
            fprintf(stderr, "max |w| %.3e above 1e-3 U\n", w_max);
            ok = 0;
        }
        if (!(fabs(ek / ek_exact - 1.0) <= energy_bound)) {
            fprintf(stderr, "E_k / E_k,exact %.6f more than %.3g off 1\n", ek / ek_exact, energy_bound);
            ok = 0;
        }
        if (!trip) ok = 0;
    }
    mrisph_solver_destroy(s);
    free(pos);
    free(vel);
    return ok ? 0 : 1;
}
