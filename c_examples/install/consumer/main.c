/* A program outside the mrisph tree, built against an installed prefix. */
#include <stdio.h>
#include "mrisph.h"

int main(void) {
    int major, minor, patch;
    mrisph_version(&major, &minor, &patch);
    double pos[2] = {0.5, 0.5}, d[1] = {0.1};
    MrisphParticles *p = NULL;
    size_t n = 0;
    if (mrisph_particles_create(&p) != MRISPH_OK || mrisph_particles_add(p, 1, pos, d) != MRISPH_OK ||
        mrisph_particles_len(p, &n) != MRISPH_OK || n != 1) {
        fprintf(stderr, "mrisph: %s\n", mrisph_last_error_message());
        return 1;
    }
    mrisph_particles_destroy(p);
    printf("consumer linked mrisph %d.%d.%d\n", major, minor, patch);
    return (major == MRISPH_VERSION_MAJOR && minor == MRISPH_VERSION_MINOR) ? 0 : 1;
}
