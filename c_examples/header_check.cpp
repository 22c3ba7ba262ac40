// Compiles include/mrisph.h as strict C++, checks the version macros against the library and a
// 3-D set's dimension.
#include <cstdio>

#include "mrisph.h"

int main() {
    int major = -1, minor = -1, patch = -1;
    mrisph_version(&major, &minor, &patch);
    if (major != MRISPH_VERSION_MAJOR || minor != MRISPH_VERSION_MINOR ||
        patch != MRISPH_VERSION_PATCH) {
        std::fprintf(stderr, "version mismatch\n");
        return 1;
    }
    static_assert(MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR, MRISPH_VERSION_MINOR, MRISPH_VERSION_PATCH) &&
                      !MRISPH_VERSION_GE(MRISPH_VERSION_MAJOR, MRISPH_VERSION_MINOR + 1, 0),
                  "MRISPH_VERSION_GE disagrees with the header's version");
    if (mrisph_check_abi(MRISPH_ABI_VERSION) != MRISPH_OK) return 1;
    MrisphParticles *p = nullptr;
    if (mrisph_particles_create(&p) != MRISPH_OK) return 1;
    size_t n = 1;
    if (mrisph_particles_len(p, &n) != MRISPH_OK || n != 0) return 1;
    mrisph_particles_destroy(p);
    int dim = 0;
    if (mrisph_particles_create_dim(3, &p) != MRISPH_OK || mrisph_particles_dim(p, &dim) != MRISPH_OK || dim != 3)
        return 1;
    mrisph_particles_destroy(p);
    std::printf("mrisph %d.%d.%d from C++\n", major, minor, patch);
    return 0;
}
