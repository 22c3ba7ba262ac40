/* Compiles include/mrisph.h as strict C99, checks the version macros against the library and
 * the dimension chosen at creation. */
#include <stdio.h>

#include "mrisph.h"

int main(void) {
    int major = -1, minor = -1, patch = -1;
    mrisph_version(&major, &minor, &patch);
    if (major != MRISPH_VERSION_MAJOR || minor != MRISPH_VERSION_MINOR ||
        patch != MRISPH_VERSION_PATCH) {
        fprintf(stderr, "header says %d.%d.%d, library says %d.%d.%d\n", MRISPH_VERSION_MAJOR,
                MRISPH_VERSION_MINOR, MRISPH_VERSION_PATCH, major, minor, patch);
        return 1;
    }
    /* MRISPH_VERSION_GE compares with the header's version: equal and older versions are
     * reached, the next patch, minor and major are not. */
    if (!MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR, MRISPH_VERSION_MINOR, MRISPH_VERSION_PATCH) ||
        !MRISPH_VERSION_GE(0, 1, 0) || !MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR, 0, 99) ||
        MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR, MRISPH_VERSION_MINOR, MRISPH_VERSION_PATCH + 1) ||
        MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR, MRISPH_VERSION_MINOR + 1, 0) ||
        MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR + 1, 0, 0)) {
        fprintf(stderr, "MRISPH_VERSION_GE disagrees with %d.%d.%d\n", MRISPH_VERSION_MAJOR,
                MRISPH_VERSION_MINOR, MRISPH_VERSION_PATCH);
        return 1;
    }
    /* The library loaded has the header's ABI. */
    if (mrisph_check_abi(MRISPH_ABI_VERSION) != MRISPH_OK || mrisph_library_abi_version() != MRISPH_ABI_VERSION) {
        fprintf(stderr, "ABI mismatch: %s\n", mrisph_last_error_message());
        return 1;
    }
    /* The dimension is chosen at creation: 2 by default, 3 on request, nothing else. */
    MrisphParticles *p2 = NULL, *p3 = NULL, *p4 = NULL;
    int dim2 = 0, dim3 = 0;
    if (mrisph_particles_create(&p2) != MRISPH_OK || mrisph_particles_dim(p2, &dim2) != MRISPH_OK ||
        mrisph_particles_create_dim(3, &p3) != MRISPH_OK || mrisph_particles_dim(p3, &dim3) != MRISPH_OK ||
        dim2 != 2 || dim3 != 3 || mrisph_particles_create_dim(4, &p4) != MRISPH_ERROR_INVALID_ARGUMENT ||
        p4 != NULL) {
        fprintf(stderr, "dimensions: %d and %d (%s)\n", dim2, dim3, mrisph_last_error_message());
        return 1;
    }
    mrisph_particles_destroy(p2);
    mrisph_particles_destroy(p3);
    /* A failing call gives a status and a message. */
    if (mrisph_particles_create(NULL) != MRISPH_ERROR_NULL_POINTER) return 1;
    printf("mrisph %d.%d.%d: %s\n", major, minor, patch, mrisph_last_error_message());
    return 0;
}
