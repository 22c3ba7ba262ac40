/* The README's C example: the Laplacian of x^2 + y^2 (exactly 4) on a 20 x 20 lattice. */
#include <stdio.h>
#include "mrisph.h"

int main(void) {
    double pos[800], d[400], phi[400], lap[400];
    for (int k = 0; k < 400; ++k) {
        double x = (k % 20 + 0.5) * 0.05, y = (k / 20 + 0.5) * 0.05;
        pos[2 * k] = x, pos[2 * k + 1] = y, d[k] = 0.05, phi[k] = x * x + y * y;
    }
    MrisphParticles *p = NULL;
    int status = mrisph_particles_create(&p);
    if (status == MRISPH_OK) status = mrisph_particles_add(p, 400, pos, d);
    if (status == MRISPH_OK)
        status = mrisph_laplacian(p, MRISPH_MR_HYBRID, MRISPH_OPERATOR_HIGH_ORDER, phi, 400, lap, 400);
    if (status != MRISPH_OK) fprintf(stderr, "mrisph: %s\n", mrisph_last_error_message());
    else printf("Laplacian at particle 210: %.12f (exact 4)\n", lap[210]);
    mrisph_particles_destroy(p);
    return status != MRISPH_OK || lap[210] < 4.0 - 1e-9 || lap[210] > 4.0 + 1e-9;
}
