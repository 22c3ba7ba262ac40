/*
 * Writes a short Taylor-Green run (resolution 0.2, 1,000 particles, 3 steps) as a VTK series
 * (OUTDIR/run.pvd + OUTDIR/run_NNNNNN.vtp), the last state also as OUTDIR/last.vtp, and the
 * fields from mrisph_solver_get_field as OUTDIR/fields.txt for vtk_check.py to compare. Checks
 * that bad paths give MRISPH_ERROR_IO with a message naming the file.
 * Usage: vtk_output OUTDIR (the folder must exist)
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mrisph.h"

#define CHECK(call)                                                                        \
    do {                                                                                   \
        if ((call) != MRISPH_OK) {                                                         \
            fprintf(stderr, "%s failed: %s\n", #call, mrisph_last_error_message());           \
            return 1;                                                                      \
        }                                                                                  \
    } while (0)

static int expect_error(int status, int expected, const char *needle) {
    if (status != expected || !strstr(mrisph_last_error_message(), needle)) {
        fprintf(stderr, "expected %s mentioning %s, got %s: %s\n", mrisph_status_name(expected),
                needle, mrisph_status_name(status), mrisph_last_error_message());
        return 1;
    }
    printf("expected failure: %s\n", mrisph_last_error_message());
    return 0;
}

static int expect_io_error(int status, const char *needle) {
    return expect_error(status, MRISPH_ERROR_IO, needle);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: vtk_output OUTDIR\n");
        return 2;
    }
    const char *dir = argv[1];
    const double pi = 3.14159265358979323846;
    double pos[2 * 1000], d[1000], vel[2 * 1000];
    size_t n = 0;
    for (int band = 0; band < 2; ++band) {
        double h = band == 0 ? 0.05 : 0.025;
        int m = (int)lround(1.0 / h);
        for (int j = 0; j < m; ++j) {
            double y = (j + 0.5) * h;
            if ((y >= 0.25 && y < 0.75) != (band == 1)) continue;
            for (int i = 0; i < m; ++i) {
                double x = (i + 0.5) * h;
                pos[2 * n] = x, pos[2 * n + 1] = y, d[n] = h;
                vel[2 * n] = -cos(2 * pi * x) * sin(2 * pi * y);
                vel[2 * n + 1] = sin(2 * pi * x) * cos(2 * pi * y);
                ++n;
            }
        }
    }
    MrisphParticles *p = NULL;
    MrisphSolver *s = NULL;
    MrisphVtkSeries *series = NULL;
    char path[4096];
    CHECK(mrisph_particles_create(&p));
    CHECK(mrisph_particles_add(p, n, pos, d));
    CHECK(mrisph_particles_set_periodic(p, 0, 0, 1, 1));
    CHECK(mrisph_solver_create(p, &s));
    mrisph_particles_destroy(p);
    CHECK(mrisph_solver_set_field(s, MRISPH_FIELD_VELOCITY, vel, 2 * n));
    snprintf(path, sizeof path, "%s/run.pvd", dir);
    CHECK(mrisph_vtk_series_create(path, &series));
    CHECK(mrisph_vtk_series_write(series, s));
    for (int k = 0; k < 3; ++k) {
        CHECK(mrisph_solver_step(s, 3.75e-3));
        CHECK(mrisph_vtk_series_write(series, s));
    }
    size_t files = 0;
    CHECK(mrisph_vtk_series_len(series, &files));
    if (files != 4) return 1;
    mrisph_vtk_series_destroy(series);
    snprintf(path, sizeof path, "%s/last.vtp", dir);
    CHECK(mrisph_solver_write_vtk(s, path));

    /* The fields as the C ABI gives them, for the comparison. */
    static double buf[2 * 1000];
    snprintf(path, sizeof path, "%s/fields.txt", dir);
    FILE *f = fopen(path, "w");
    if (!f) return 1;
    const int fields[6] = {MRISPH_FIELD_POSITION, MRISPH_FIELD_VELOCITY, MRISPH_FIELD_PRESSURE,
                           MRISPH_FIELD_DENSITY, MRISPH_FIELD_SPACING, MRISPH_FIELD_SMOOTHING_LENGTH};
    const char *names[6] = {"position", "velocity", "pressure", "density", "spacing", "smoothing_length"};
    for (int k = 0; k < 6; ++k) {
        size_t len = 0;
        CHECK(mrisph_solver_field_len(s, fields[k], &len));
        CHECK(mrisph_solver_get_field(s, fields[k], buf, len));
        fprintf(f, "%s %zu", names[k], len);
        for (size_t i = 0; i < len; ++i) fprintf(f, " %.17g", buf[i]);
        fprintf(f, "\n");
    }
    fclose(f);

    /* Bad paths: an I/O status and a message naming the file; nothing else changes. */
    int bad = 0;
    bad |= expect_io_error(mrisph_solver_write_vtk(s, "/nonexistent-mrisph-dir/x.vtp"), "/nonexistent-mrisph-dir/x.vtp");
    bad |= expect_io_error(mrisph_vtk_series_create("/nonexistent-mrisph-dir/run.pvd", &series), "folder does not exist");
    bad |= expect_error(mrisph_vtk_series_create("run.txt", &series), MRISPH_ERROR_INVALID_ARGUMENT,
                        "must end in .pvd");
    if (series != NULL) bad = 1;
    MrisphStats stats;
    stats.size = sizeof stats;
    CHECK(mrisph_solver_get_stats(s, &stats));
    printf("output time %.4f s over %llu steps\n", stats.time_output, (unsigned long long)stats.steps);
    if (!(stats.time_output > 0)) bad = 1;
    mrisph_solver_destroy(s);
    return bad;
}
