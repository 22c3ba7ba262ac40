/* A program outside the mrisph tree, built against an installed prefix. It checks that the
 * library it loaded has the ABI of the header it was compiled against (mrisph_check_abi), and
 * that a mismatched ABI version is refused. CONSUMER_HEADER_ABI stands for the header's ABI
 * version; the install test also builds it with a wrong one, which must exit with status 3. */
#include <stdio.h>
#include <string.h>
#include "mrisph.h"

#ifndef CONSUMER_HEADER_ABI
#define CONSUMER_HEADER_ABI MRISPH_ABI_VERSION
#endif

#if !MRISPH_VERSION_GE(0, 3, 0) || MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR, MRISPH_VERSION_MINOR, MRISPH_VERSION_PATCH + 1)
#error "MRISPH_VERSION_GE disagrees with the header's version"
#endif

int main(void) {
    if (mrisph_check_abi(CONSUMER_HEADER_ABI) != MRISPH_OK) {
        fprintf(stderr, "consumer: %s\n", mrisph_last_error_message());
        return 3;
    }
    /* A deliberately wrong ABI version must be refused, with both versions named. */
    char wrong[32], right[32];
    snprintf(wrong, sizeof wrong, "ABI version %d", MRISPH_ABI_VERSION + 1);
    snprintf(right, sizeof right, "ABI version %d", MRISPH_ABI_VERSION);
    if (mrisph_check_abi(MRISPH_ABI_VERSION + 1) != MRISPH_ERROR_ABI_MISMATCH ||
        !strstr(mrisph_last_error_message(), wrong) || !strstr(mrisph_last_error_message(), right) ||
        mrisph_library_abi_version() != MRISPH_ABI_VERSION) {
        fprintf(stderr, "consumer: a mismatched ABI version was not refused: %s\n", mrisph_last_error_message());
        return 1;
    }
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
    printf("consumer linked mrisph %d.%d.%d (ABI version %d)\n", major, minor, patch, mrisph_library_abi_version());
    return (major == MRISPH_VERSION_MAJOR && minor == MRISPH_VERSION_MINOR) ? 0 : 1;
}
