/* Compiles include/mrisph.h as strict C99 and checks the version macros against the library. */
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
    /* A failing call gives a status and a message. */
    if (mrisph_particles_create(NULL) != MRISPH_ERROR_NULL_POINTER) return 1;
    printf("mrisph %d.%d.%d: %s\n", major, minor, patch, mrisph_last_error_message());
    return 0;
}
