/*
 * Hostile-input suite for the mrisph C ABI: random sequences of calls to every exported function
 * with random arguments drawn from pools of hostile values: NULL, live, destroyed, garbage and
 * wrong-kind handles; zero, short, long and huge lengths; NaN, infinite, negative, denormal and
 * huge numbers; unknown mode, order, field, parameter and colour codes; bad and odd paths;
 * particle sets that are empty, single, coincident, outside the periodic box or too small for
 * it. Every call must return MRISPH_OK or a status that its own "Errors:" paragraph in mrisph.h
 * lists, never MRISPH_ERROR_INTERNAL; the program must not crash, hang or leak (ctest runs it
 * plain, under -fsanitize=address,undefined and under valgrind).
 *
 * The list of functions and of each one's documented statuses is not written here: CMake
 * generates hostile_table.h from mrisph.h at build time (hostile_table.py), with one enumerator
 * CALL_<function> per function of the header. one_call() switches over that enum with one case
 * per function and no default, so with -Wall -Werror a function added to the header without a
 * case here fails the build; a function never called in a run of 1,000 calls or more fails it.
 * To cover a new function, add `case CALL_<name>: status = <name>(<hostile arguments>); break;`
 * (leave `status` alone for a function that returns no status).
 *
 * Buffers are always at least as long as any length the library may accept for them, so every
 * out-of-range access would be the library's fault; lengths that do not match are rejected
 * before any element is touched.
 *
 * Usage: hostile [CALLS] [SEED] [DIR]   (defaults 20000, 1, the current directory)
 */
#define _POSIX_C_SOURCE 200809L
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hostile_table.h"
#include "mrisph.h"

#define BUF 4096 /* doubles per buffer: more than any accepted length below */

static uint64_t rng_state;
static uint64_t next(void) {
    rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return rng_state >> 11;
}
static size_t pick(size_t n) { return (size_t)(next() % n); }

/* Argument shapes seen: a set of 64-bit hashes. */
#define SHAPES 65536
static uint64_t shapes[SHAPES];
static size_t shape_count;
static uint64_t shape;
static void mix(uint64_t v) { shape = (shape ^ v) * 1099511628211ULL; }
static void record_shape(void) {
    size_t k = (size_t)(shape % SHAPES);
    while (shapes[k] && shapes[k] != shape) k = (k + 1) % SHAPES;
    if (!shapes[k]) shapes[k] = shape, ++shape_count;
}

static double buffers[4][BUF];
static double pool_double(void) {
    static const double v[] = {0.0, -0.0, 1.0, -1.0, 0.5, 1.3, 2.0, 1e-3, 3.75e-3, 1e-310, -1e-310,
                               DBL_MIN, 1e308, -1e308, 1e15, 1e20, 1000.0, 1e6, 0.0125, 0.05};
    size_t k = pick(sizeof v / sizeof v[0] + 3);
    if (k == sizeof v / sizeof v[0]) return NAN;
    if (k == sizeof v / sizeof v[0] + 1) return INFINITY;
    if (k == sizeof v / sizeof v[0] + 2) return -INFINITY;
    mix(k);
    return v[k];
}
static int pool_int(void) {
    static const int v[] = {-1, 0, 1, 2, 3, 4, 5, 7, 9, 12, 15, 16, 17, 18, 22, 24, 25, 100, INT_MAX, INT_MIN};
    size_t k = pick(sizeof v / sizeof v[0]);
    mix(100 + k);
    return v[k];
}
static size_t pool_size(size_t n) {
    size_t v[] = {0, 1, 2, n > 0 ? n - 1 : 0, n, n + 1, 2 * n, 2 * n > 0 ? 2 * n - 1 : 0, 3 * n, SIZE_MAX, SIZE_MAX / 2,
                  SIZE_MAX / 8 + 1, 1000};
    size_t k = pick(sizeof v / sizeof v[0]);
    mix(200 + k);
    size_t s = v[k];
    /* Lengths up to BUF / 3 are backed by the buffers; larger ones must be rejected unread. */
    if (s > BUF / 3 && s < SIZE_MAX / 8) s = BUF / 3 + 1 + (s % 7);
    return s;
}
/* Thread counts: 0 (every core), small ones, the limit and beyond it. */
static size_t pool_threads(void) {
    static const size_t v[] = {0, 1, 2, 3, 256, 257, SIZE_MAX};
    size_t k = pick(sizeof v / sizeof v[0]);
    mix(250 + k);
    /* The limit itself (256 threads) only rarely: it is legal but slow under valgrind. */
    if (k == 4 && pick(20)) k = 2;
    return v[k];
}

static double *pool_buffer(void) {
    size_t k = pick(6);
    mix(300 + k);
    if (k == 0) return NULL;
    return buffers[k % 4];
}

/* Handle pools. */
#define HANDLES 6
static MrisphParticles *particles[HANDLES];
static MrisphSolver *solvers[HANDLES];
static MrisphVtkSeries *series[HANDLES];
static int garbage_word[16];

static void *pool_handle(void **live) {
    size_t k = pick(2 * HANDLES + 3);
    mix(400 + k);
    /* live, NULL (never filled) or destroyed (kept after destroy) */
    if (k < 2 * HANDLES) return live[k % HANDLES];
    if (k == 2 * HANDLES) return NULL;
    if (k == 2 * HANDLES + 1) return (void *)garbage_word;
    /* A handle of another kind. */
    void *other = pick(2) ? (void *)solvers[pick(HANDLES)] : (void *)particles[pick(HANDLES)];
    return other;
}

static char dir[2048];
static const char *pool_path(const char *ext) {
    static char path[8192];
    size_t k = pick(7);
    mix(500 + k);
    switch (k) {
    case 0: return NULL;
    case 1: return "";
    case 2: snprintf(path, sizeof path, "%s/hostile_%d%s", dir, (int)pick(3), ext); return path;
    case 3: return "/nonexistent-mrisph/x.bin";
    case 4: snprintf(path, sizeof path, "%s", dir); return path; /* a directory */
    case 5:
        memset(path, 'a', 6000);
        path[6000] = 0;
        return path;
    default: snprintf(path, sizeof path, "%s/hostile_damaged%s", dir, ext); return path;
    }
}

static void fill_buffers(void) {
    for (int b = 0; b < 4; ++b)
        for (int i = 0; i < BUF; ++i) {
            size_t k = pick(20);
            buffers[b][i] = k < 16 ? (double)(i % 40) * 0.025 + 0.0125 : pool_double();
        }
}

/* A valid 10 x 10 lattice, spacing 0.1, for fresh particle sets, and a 5 x 5 x 5 one, spacing
 * 0.2, for fresh 3-D sets. */
static double lattice_pos[200], lattice_d[100];
static double lattice3_pos[375], lattice3_d[125];

/* Dimensions: mostly 2 or 3, sometimes hostile (0, 1, 4, negative, huge). */
static int pool_dim(void) {
    static const int v[] = {2, 3, 0, 1, 4, -2, INT_MAX};
    size_t k = pick(3) ? pick(2) : pick(sizeof v / sizeof v[0]);
    mix(800 + k);
    return v[k];
}

static void log_sink(int level, const char *message, void *user) {
    (void)level, (void)user;
    if (!message) abort();
}

/* A step callback that reads the solver through its handle and sometimes stops the run. */
static int hostile_step(const MrisphSolver *s, void *user) {
    double t = 0;
    if (mrisph_solver_time(s, &t) != MRISPH_OK) abort();
    return user != NULL && pick(2);
}

static long histogram[HOSTILE_LAST_STATUS + 1];
static long calls_per_function[HOSTILE_FUNCTIONS];

/* Fails the suite unless `status` is MRISPH_OK or one that the function's header entry lists
 * (MRISPH_ERROR_INTERNAL never is); a failure must leave a message. */
static void count(int status, enum hostile_function f) {
    const char *name = hostile_function_name[f];
    if (status == MRISPH_ERROR_INTERNAL) {
        fprintf(stderr, "%s: internal error: %s\n", name, mrisph_last_error_message());
        exit(1);
    }
    if (status < 0 || status > HOSTILE_LAST_STATUS || !((hostile_documented[f] >> status) & 1)) {
        fprintf(stderr, "%s returned %s (%d), which its header entry does not list: %s\n", name,
                mrisph_status_name(status), status, mrisph_last_error_message());
        exit(1);
    }
    if (strlen(mrisph_last_error_message()) == 0) exit(1);
    histogram[status]++;
}

/* Small bounds and spacings for the lattice makers: hostile, but never more than a few thousand
 * particles when accepted. */
static double pool_bound(void) {
    static const double v[] = {0.0, 0.5, 1.0, -1.0, 0.3};
    size_t k = pick(sizeof v / sizeof v[0] + 2);
    mix(600 + k);
    if (k == sizeof v / sizeof v[0]) return NAN;
    if (k == sizeof v / sizeof v[0] + 1) return INFINITY;
    return v[k];
}
static double pool_spacing(void) {
    static const double v[] = {0.1, 0.05, 0.25, 0.0, -0.1, 1e-310, 0.3};
    size_t k = pick(sizeof v / sizeof v[0] + 1);
    mix(700 + k);
    if (k == sizeof v / sizeof v[0]) return NAN;
    return v[k];
}

static void one_call(enum hostile_function f) {
    shape = 14695981039346656037ULL;
    mix((uint64_t)f);
    calls_per_function[f]++;
    int status = MRISPH_OK;
    size_t n = 100, out_n = 0;
    double value = 0;
    int a = 0, b = 0, c = 0;
    MrisphStats stats;
    /* Usually the right size, sometimes one the library must refuse. */
    stats.size = pick(4) ? sizeof stats : pick(2) ? 0 : sizeof stats - 8;
    /* One case per enumerator and no default: -Wswitch (in -Wall) makes a missing one an error. */
    switch (f) {
    case CALL_mrisph_version: mrisph_version(pick(2) ? &a : NULL, pick(2) ? &b : NULL, pick(2) ? &c : NULL); break;
    case CALL_mrisph_library_abi_version:
        if (mrisph_library_abi_version() != MRISPH_ABI_VERSION) exit(1);
        break;
    case CALL_mrisph_check_abi: status = mrisph_check_abi(pick(2) ? MRISPH_ABI_VERSION : pool_int()); break;
    case CALL_mrisph_last_error_message: if (!mrisph_last_error_message()) exit(1); break;
    case CALL_mrisph_status_name: if (!mrisph_status_name(pool_int())) exit(1); break;
    case CALL_mrisph_gradient: case CALL_mrisph_laplacian: case CALL_mrisph_hessian: {
        MrisphParticles *p = pool_handle((void **)particles);
        size_t len = pool_size(n), out_len = pool_size(n);
        int (*fn)(const MrisphParticles *, int, int, const double *, size_t, double *, size_t) =
            f == CALL_mrisph_gradient ? mrisph_gradient : f == CALL_mrisph_laplacian ? mrisph_laplacian : mrisph_hessian;
        status = fn(p, pool_int(), pick(3) ? (int)pick(2) : pool_int(), pool_buffer(), len, pool_buffer(), out_len);
        break;
    }
    case CALL_mrisph_stencil_fallbacks: status = mrisph_stencil_fallbacks(pool_handle((void **)particles), pool_int(), pick(2) ? &out_n : NULL, pick(2) ? &out_n : NULL); break;
    case CALL_mrisph_solver_write_vtk: status = mrisph_solver_write_vtk(pool_handle((void **)solvers), pool_path(".vtp")); break;
    case CALL_mrisph_vtk_series_create: {
        size_t k = pick(HANDLES);
        mrisph_vtk_series_destroy(series[k]); /* keep the pointer: later calls see a destroyed handle */
        MrisphVtkSeries *fresh = (MrisphVtkSeries *)garbage_word;
        status = mrisph_vtk_series_create(pool_path(".pvd"), pick(4) ? &fresh : NULL);
        if (status == MRISPH_OK) series[k] = fresh;
        else if (fresh != NULL && fresh != (MrisphVtkSeries *)garbage_word) exit(1);
        break;
    }
    case CALL_mrisph_vtk_series_write: status = mrisph_vtk_series_write(pool_handle((void **)series), pool_handle((void **)solvers)); break;
    case CALL_mrisph_vtk_series_len: status = mrisph_vtk_series_len(pool_handle((void **)series), pick(2) ? &out_n : NULL); break;
    case CALL_mrisph_vtk_series_destroy: mrisph_vtk_series_destroy(pool_handle((void **)series)); break;
    case CALL_mrisph_write_png: {
        MrisphPanel panels[3];
        for (int k = 0; k < 3; ++k) {
            size_t pn = pool_size(n);
            if (pn > BUF / 3) pn = pick(2) ? SIZE_MAX / 2 : BUF / 3;
            MrisphPanel panel = {pick(4) ? "panel" : NULL, pn, pool_buffer(), pool_buffer(), pool_buffer()};
            panels[k] = panel;
        }
        size_t np = pick(5);
        if (np > 3) np = 3;
        status = mrisph_write_png(pool_path(".png"), np, pick(5) ? panels : NULL, pool_int(), pool_double(), pool_double(),
                                  pick(3) ? "label" : NULL, (uint32_t)pool_int());
        break;
    }
    case CALL_mrisph_particles_create: {
        size_t k = pick(HANDLES);
        mrisph_particles_destroy(particles[k]); /* pointer kept: now a destroyed handle */
        MrisphParticles *fresh = NULL;
        status = mrisph_particles_create(pick(5) ? &fresh : NULL);
        if (status == MRISPH_OK) {
            particles[k] = fresh;
            if (pick(2)) mrisph_particles_add(fresh, 100, lattice_pos, lattice_d);
        }
        break;
    }
    case CALL_mrisph_particles_create_dim: {
        size_t k = pick(HANDLES);
        mrisph_particles_destroy(particles[k]); /* pointer kept: now a destroyed handle */
        MrisphParticles *fresh = (MrisphParticles *)garbage_word;
        int dim = pool_dim();
        status = mrisph_particles_create_dim(dim, pick(5) ? &fresh : NULL);
        if (status == MRISPH_OK) {
            int got = 0;
            particles[k] = fresh;
            if (mrisph_particles_dim(fresh, &got) != MRISPH_OK || got != dim) exit(1);
            if (pick(2)) {
                if (dim == 3) mrisph_particles_add(fresh, 125, lattice3_pos, lattice3_d);
                else mrisph_particles_add(fresh, 100, lattice_pos, lattice_d);
            }
        } else if (fresh != NULL && fresh != (MrisphParticles *)garbage_word) {
            exit(1);
        }
        break;
    }
    case CALL_mrisph_particles_dim: status = mrisph_particles_dim(pool_handle((void **)particles), pick(4) ? &a : NULL); break;
    case CALL_mrisph_solver_dim: status = mrisph_solver_dim(pool_handle((void **)solvers), pick(4) ? &a : NULL); break;
    case CALL_mrisph_particles_add_block_3d:
        status = mrisph_particles_add_block_3d(pool_handle((void **)particles), pick(3) ? (int)pick(2) : pool_int(),
                                               pool_bound(), pool_bound(), pool_bound(), pool_bound(), pool_bound(),
                                               pool_bound(), pool_spacing());
        break;
    case CALL_mrisph_particles_add_tank_walls_3d: {
        static const size_t layers[] = {0, 1, 2, 3, SIZE_MAX};
        status = mrisph_particles_add_tank_walls_3d(pool_handle((void **)particles), pool_bound(), pool_bound(),
                                                    pool_bound(), pool_bound(), pool_bound(), pool_bound(),
                                                    pool_spacing(), layers[pick(5)]);
        break;
    }
    case CALL_mrisph_particles_set_periodic_axes_3d:
        status = mrisph_particles_set_periodic_axes_3d(
            pool_handle((void **)particles), pick(3) ? (int)pick(2) : pool_int(), pick(3) ? (int)pick(2) : pool_int(),
            pick(3) ? (int)pick(2) : pool_int(), pool_double(), pool_double(), pool_double(), pool_double(),
            pool_double(), pool_double());
        break;
    case CALL_mrisph_particles_set_periodic_3d:
        status = mrisph_particles_set_periodic_3d(pool_handle((void **)particles), pool_double(), pool_double(),
                                                  pool_double(), pool_double(), pool_double(), pool_double());
        break;
    case CALL_mrisph_solver_load_dim: {
        /* A checkpoint of either dimension (the pool's solvers are 2-D and 3-D) loaded as 2-D,
         * as 3-D or as a hostile dimension. */
        size_t k = pick(HANDLES);
        mrisph_solver_destroy(solvers[k]);
        MrisphSolver *fresh = (MrisphSolver *)garbage_word;
        status = mrisph_solver_load_dim(pool_path(".ckpt"), pool_dim(), pick(5) ? &fresh : NULL);
        if (status == MRISPH_OK) solvers[k] = fresh;
        else if (fresh != NULL && fresh != (MrisphSolver *)garbage_word) exit(1);
        break;
    }
    case CALL_mrisph_particles_destroy: mrisph_particles_destroy(pool_handle((void **)particles)); break;
    case CALL_mrisph_particles_add: {
        size_t len = pool_size(n);
        /* D values per particle, D up to 3. */
        if (len > BUF / 3 && len < SIZE_MAX / 8) len = BUF / 3;
        status = mrisph_particles_add(pool_handle((void **)particles), len, pool_buffer(), pool_buffer());
        break;
    }
    case CALL_mrisph_particles_set_periodic: status = mrisph_particles_set_periodic(pool_handle((void **)particles), pool_double(), pool_double(), pool_double(), pool_double()); break;
    case CALL_mrisph_particles_len: status = mrisph_particles_len(pool_handle((void **)particles), pick(4) ? &out_n : NULL); break;
    case CALL_mrisph_particles_get_positions: status = mrisph_particles_get_positions(pool_handle((void **)particles), pool_buffer(), pool_size(n)); break;
    case CALL_mrisph_particles_get_spacing: status = mrisph_particles_get_spacing(pool_handle((void **)particles), pool_buffer(), pool_size(n)); break;
    case CALL_mrisph_particles_set_smoothing_ratio: status = mrisph_particles_set_smoothing_ratio(pool_handle((void **)particles), pool_double()); break;
    case CALL_mrisph_particles_set_taylor_weight: status = mrisph_particles_set_taylor_weight(pool_handle((void **)particles), pool_int()); break;
    case CALL_mrisph_particles_set_max_condition: status = mrisph_particles_set_max_condition(pool_handle((void **)particles), pool_double()); break;
    case CALL_mrisph_particles_set_threads: status = mrisph_particles_set_threads(pool_handle((void **)particles), pool_threads()); break;
    case CALL_mrisph_solver_create: {
        size_t k = pick(HANDLES);
        mrisph_solver_destroy(solvers[k]);
        MrisphSolver *fresh = (MrisphSolver *)garbage_word;
        status = mrisph_solver_create(pool_handle((void **)particles), pick(5) ? &fresh : NULL);
        if (status == MRISPH_OK) solvers[k] = fresh;
        else if (fresh != NULL && fresh != (MrisphSolver *)garbage_word) exit(1);
        break;
    }
    case CALL_mrisph_solver_destroy: mrisph_solver_destroy(pool_handle((void **)solvers)); break;
    case CALL_mrisph_solver_set_mr_mode: status = mrisph_solver_set_mr_mode(pool_handle((void **)solvers), pool_int()); break;
    case CALL_mrisph_solver_set_threads: status = mrisph_solver_set_threads(pool_handle((void **)solvers), pool_threads()); break;
    case CALL_mrisph_solver_set_parameter: status = mrisph_solver_set_parameter(pool_handle((void **)solvers), pool_int(), pool_double()); break;
    case CALL_mrisph_solver_get_parameter: status = mrisph_solver_get_parameter(pool_handle((void **)solvers), pool_int(), pick(4) ? &value : NULL); break;
    case CALL_mrisph_solver_field_len: status = mrisph_solver_field_len(pool_handle((void **)solvers), pool_int(), pick(4) ? &out_n : NULL); break;
    case CALL_mrisph_solver_get_field: status = mrisph_solver_get_field(pool_handle((void **)solvers), pick(2) ? (int)pick(6) : pool_int(), pool_buffer(), pool_size(n)); break;
    case CALL_mrisph_solver_set_field: status = mrisph_solver_set_field(pool_handle((void **)solvers), pick(2) ? (int)pick(6) : pool_int(), pool_buffer(), pool_size(n)); break;
    case CALL_mrisph_solver_step: status = mrisph_solver_step(pool_handle((void **)solvers), pick(2) ? 1e-3 : pool_double()); break;
    case CALL_mrisph_solver_set_log_callback: status = mrisph_solver_set_log_callback(pool_handle((void **)solvers), pick(2) ? log_sink : NULL, NULL, pool_int()); break;
    case CALL_mrisph_solver_time: status = mrisph_solver_time(pool_handle((void **)solvers), pick(4) ? &value : NULL); break;
    case CALL_mrisph_solver_get_stats: status = mrisph_solver_get_stats(pool_handle((void **)solvers), pick(4) ? &stats : NULL); break;
    case CALL_mrisph_solver_save: status = mrisph_solver_save(pool_handle((void **)solvers), pool_path(".ckpt")); break;
    case CALL_mrisph_solver_set_int_parameter: status = mrisph_solver_set_int_parameter(pool_handle((void **)solvers), pool_int(), pool_int()); break;
    case CALL_mrisph_solver_get_int_parameter: {
        int code = 0;
        status = mrisph_solver_get_int_parameter(pool_handle((void **)solvers), pool_int(), pick(4) ? &code : NULL);
        break;
    }
    case CALL_mrisph_advance_options_default: {
        MrisphAdvanceOptions o;
        memset(&o, 0, sizeof o);
        o.size = pick(4) ? sizeof o : pool_size(n);
        status = mrisph_advance_options_default(pick(5) ? &o : NULL);
        break;
    }
    case CALL_mrisph_solver_advance: {
        /* Hostile options, bounded to two steps (the defaults with an end time of 1e308 would
         * step for hours). */
        MrisphAdvanceOptions o;
        MrisphAdvanceReport r;
        o.size = sizeof o;
        mrisph_advance_options_default(&o);
        if (pick(2)) o.cfl = pool_double();
        if (pick(2)) o.fixed_dt = pool_double();
        if (pick(2)) o.max_retries = pool_int();
        if (pick(2)) o.retry_factor = pool_double();
        if (pick(2)) o.reference_dt = pool_double();
        if (pick(2)) o.blow_up_fraction = pool_double();
        o.max_steps = 1 + pick(2);
        o.on_step = pick(2) ? hostile_step : NULL;
        o.user_data = pick(2) ? &r : NULL;
        if (pick(5) == 0) o.size = pool_size(n);
        r.size = pick(5) ? sizeof r : pool_size(n);
        /* NULL options (the defaults: no step limit) only with an end time that takes no step,
         * the solver's own time or NaN: a solver given a hostile velocity (1e20 m/s) would
         * otherwise step for ever at its tiny suggested step, since the blow-up reference is
         * that same first step. */
        MrisphSolver *target = pool_handle((void **)solvers);
        int with_options = pick(4) != 0;
        double t_end = NAN;
        if (with_options) t_end = pool_double();
        else if (pick(2) && mrisph_solver_time(target, &t_end) != MRISPH_OK) t_end = NAN;
        status = mrisph_solver_advance(target, t_end, with_options ? &o : NULL, pick(4) ? &r : NULL);
        break;
    }
    case CALL_mrisph_particles_add_kind: {
        size_t len = pool_size(n);
        /* D values per particle, D up to 3. */
        if (len > BUF / 3 && len < SIZE_MAX / 8) len = BUF / 3;
        status = mrisph_particles_add_kind(pool_handle((void **)particles), pick(3) ? (int)pick(2) : pool_int(), len,
                                           pool_buffer(), pool_buffer());
        break;
    }
    case CALL_mrisph_particles_add_block:
        status = mrisph_particles_add_block(pool_handle((void **)particles), pick(3) ? (int)pick(2) : pool_int(),
                                            pool_bound(), pool_bound(), pool_bound(), pool_bound(), pool_spacing());
        break;
    case CALL_mrisph_particles_add_tank_walls: {
        static const size_t layers[] = {0, 1, 4, 7, SIZE_MAX};
        status = mrisph_particles_add_tank_walls(pool_handle((void **)particles), pool_bound(), pool_bound(), pool_bound(),
                                                 pool_bound(), pool_spacing(), layers[pick(5)]);
        break;
    }
    case CALL_mrisph_particles_set_periodic_axes:
        status = mrisph_particles_set_periodic_axes(pool_handle((void **)particles), pick(3) ? (int)pick(2) : pool_int(),
                                                    pick(3) ? (int)pick(2) : pool_int(), pool_double(), pool_double(),
                                                    pool_double(), pool_double());
        break;
    case CALL_mrisph_solver_suggest_dt:
        status = mrisph_solver_suggest_dt(pool_handle((void **)solvers), pool_double(), pick(4) ? &value : NULL);
        break;
    case CALL_mrisph_solver_load: {
        /* Load, sometimes from a damaged copy of a checkpoint. */
        size_t k = pick(HANDLES);
        mrisph_solver_destroy(solvers[k]);
        if (pick(3) == 0) {
            char src[4096], dst[4096];
            snprintf(src, sizeof src, "%s/hostile_%d.ckpt", dir, (int)pick(3));
            snprintf(dst, sizeof dst, "%s/hostile_damaged.ckpt", dir);
            FILE *in = fopen(src, "rb"), *out = fopen(dst, "wb");
            if (in && out) {
                static unsigned char bytes[1 << 20];
                size_t len = fread(bytes, 1, sizeof bytes, in);
                if (len > 0) {
                    size_t cut = pick(2) ? len : pick(len);
                    if (cut > 0) bytes[pick(cut)] ^= (unsigned char)(1 + pick(255));
                    fwrite(bytes, 1, cut, out);
                }
            }
            if (in) fclose(in);
            if (out) fclose(out);
        }
        MrisphSolver *fresh = (MrisphSolver *)garbage_word;
        status = mrisph_solver_load(pool_path(".ckpt"), pick(5) ? &fresh : NULL);
        if (status == MRISPH_OK) solvers[k] = fresh;
        else if (fresh != NULL && fresh != (MrisphSolver *)garbage_word) exit(1);
        break;
    }
    }
    mix((uint64_t)status);
    record_shape();
    if (!hostile_returns_status[f] && status != MRISPH_OK) exit(1);
    count(status, f);
}

/* A destroyed handle stays refused after new handles of every kind are created (handle values
 * are never reused, so the allocator handing the memory out again cannot revive it). */
static int check_stale_handles(void) {
    MrisphParticles *p = NULL, *fresh_p = NULL;
    MrisphSolver *s = NULL, *fresh_s = NULL;
    MrisphVtkSeries *v = NULL, *fresh_v = NULL;
    char pvd[4096];
    size_t count_out = 0;
    double t = 0;
    snprintf(pvd, sizeof pvd, "%s/hostile_stale.pvd", dir);
    if (mrisph_particles_create(&p) || mrisph_particles_add(p, 100, lattice_pos, lattice_d) ||
        mrisph_solver_create(p, &s) || mrisph_vtk_series_create(pvd, &v))
        return 1;
    mrisph_particles_destroy(p);
    mrisph_solver_destroy(s);
    mrisph_vtk_series_destroy(v);
    for (int k = 0; k < 100; ++k) {
        mrisph_particles_destroy(fresh_p);
        mrisph_solver_destroy(fresh_s);
        mrisph_vtk_series_destroy(fresh_v);
        if (mrisph_particles_create(&fresh_p) || mrisph_particles_add(fresh_p, 100, lattice_pos, lattice_d) ||
            mrisph_solver_create(fresh_p, &fresh_s) || mrisph_vtk_series_create(pvd, &fresh_v))
            return 1;
        if (fresh_p == p || (void *)fresh_s == (void *)s || (void *)fresh_v == (void *)v) {
            fprintf(stderr, "a destroyed handle value was given out again\n");
            return 1;
        }
        if (mrisph_particles_len(p, &count_out) != MRISPH_ERROR_INVALID_HANDLE ||
            mrisph_solver_time(s, &t) != MRISPH_ERROR_INVALID_HANDLE ||
            mrisph_vtk_series_len(v, &count_out) != MRISPH_ERROR_INVALID_HANDLE) {
            fprintf(stderr, "a destroyed handle was accepted after new creations\n");
            return 1;
        }
        if (!strstr(mrisph_last_error_message(), "destroyed")) {
            fprintf(stderr, "unclear message for a destroyed handle: %s\n", mrisph_last_error_message());
            return 1;
        }
    }
    mrisph_particles_destroy(fresh_p);
    mrisph_solver_destroy(fresh_s);
    mrisph_vtk_series_destroy(fresh_v);
    return 0;
}

int main(int argc, char **argv) {
    long calls = argc > 1 ? atol(argv[1]) : 20000;
    rng_state = argc > 2 ? strtoull(argv[2], NULL, 10) : 1;
    snprintf(dir, sizeof dir, "%s", argc > 3 ? argv[3] : ".");
    for (int j = 0; j < 10; ++j)
        for (int i = 0; i < 10; ++i) {
            lattice_pos[2 * (10 * j + i)] = 0.05 + 0.1 * i;
            lattice_pos[2 * (10 * j + i) + 1] = 0.05 + 0.1 * j;
            lattice_d[10 * j + i] = 0.1;
        }
    for (int k = 0; k < 125; ++k) {
        lattice3_pos[3 * k] = 0.1 + 0.2 * (k % 5);
        lattice3_pos[3 * k + 1] = 0.1 + 0.2 * (k / 5 % 5);
        lattice3_pos[3 * k + 2] = 0.1 + 0.2 * (k / 25);
        lattice3_d[k] = 0.2;
    }
    /* Seed the pools with the shapes the suite must meet: a lattice, a single particle,
     * coincident particles, particles outside a periodic box, an empty set, a 3-D lattice
     * (with a solver of its own). */
    for (int k = 0; k < HANDLES - 1; ++k) mrisph_particles_create(&particles[k]);
    mrisph_particles_create_dim(3, &particles[HANDLES - 1]);
    mrisph_particles_add(particles[HANDLES - 1], 125, lattice3_pos, lattice3_d);
    mrisph_particles_add(particles[0], 100, lattice_pos, lattice_d);
    mrisph_particles_set_periodic(particles[0], 0, 0, 1, 1);
    mrisph_particles_add(particles[1], 1, lattice_pos, lattice_d);
    double same[8] = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
    mrisph_particles_add(particles[2], 4, same, lattice_d);
    double outside[200];
    for (int i = 0; i < 200; ++i) outside[i] = lattice_pos[i] + 3.0;
    mrisph_particles_add(particles[3], 100, outside, lattice_d);
    mrisph_particles_set_periodic(particles[3], 0, 0, 1, 1);
    mrisph_particles_add(particles[4], 100, lattice_pos, lattice_d);
    for (int k = 0; k < 4; ++k) mrisph_solver_create(particles[k], &solvers[k]);
    mrisph_solver_create(particles[HANDLES - 1], &solvers[4]);
    if (check_stale_handles()) return 1;
    for (long k = 0; k < calls; ++k) {
        if (k % 500 == 0) fill_buffers();
        one_call((enum hostile_function)pick(HOSTILE_FUNCTIONS));
    }
    for (int k = 0; k < HANDLES; ++k) {
        mrisph_particles_destroy(particles[k]);
        mrisph_solver_destroy(solvers[k]);
        mrisph_vtk_series_destroy(series[k]);
    }
    printf("hostile: %ld calls to the %d functions of mrisph.h, %zu distinct argument shapes\nstatuses:", calls,
           HOSTILE_FUNCTIONS, shape_count);
    for (int s = 0; s <= HOSTILE_LAST_STATUS; ++s)
        if (histogram[s]) printf(" %s %ld,", mrisph_status_name(s), histogram[s]);
    printf("\n");
    for (int f = 0; f < HOSTILE_FUNCTIONS; ++f)
        if (!calls_per_function[f] && calls >= 1000) {
            fprintf(stderr, "%s never called\n", hostile_function_name[f]);
            return 1;
        }
    return 0;
}
