// mrisph from C++17 through the wrapper c_examples/cpp/mrisph.hpp (RAII handles, errors as
// exceptions, buffers D values wide). In 2-D (the wrapper's default dimension): the high-order
// Laplacian of a quadratic on a jitter-free lattice (exact), then five hybrid-mode Taylor-Green
// steps at resolution 0.4 with the energy checked. In 3-D: the Hessian of a quadratic (six
// values per particle, exact), then the Taylor-Green vortex extruded along z in a box periodic
// along all three axes, with w and the energy checked against the exact decay, and a checkpoint
// loaded back as 3-D (bitwise) and refused as 2-D.
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrisph.hpp"

namespace {

constexpr double pi = 3.14159265358979323846;

void require(bool ok, const std::string &what) {
    if (!ok) throw std::runtime_error(what);
}

// 1. The Laplacian of x^2 + 3xy + 2y^2 is exactly 6 (2-D, 30 x 30 lattice).
void laplacian_2d() {
    std::vector<double> pos, d, phi;
    for (int j = 0; j < 30; ++j)
        for (int i = 0; i < 30; ++i) {
            double x = (i + 0.5) / 30.0, y = (j + 0.5) / 30.0;
            pos.insert(pos.end(), {x, y});
            d.push_back(1.0 / 30.0);
            phi.push_back(x * x + 3 * x * y + 2 * y * y);
        }
    mrisph::Particles p;
    require(p.dim() == 2, "the default dimension is not 2");
    p.add(pos, d);
    for (double v : p.laplacian(MRISPH_MR_VARIABLE, MRISPH_OPERATOR_HIGH_ORDER, phi))
        require(std::fabs(v - 6.0) <= 1e-9, "2-D Laplacian not exact: " + std::to_string(v));
}

// 2. Five Taylor-Green steps in hybrid mode (2-D, resolution 0.4: 4,000 particles).
void taylor_green_2d() {
    std::vector<double> pos, d, vel;
    for (int band = 0; band < 2; ++band) {
        double h = band == 0 ? 0.025 : 0.0125;
        int m = static_cast<int>(std::lround(1.0 / h));
        for (int j = 0; j < m; ++j) {
            double y = (j + 0.5) * h;
            if ((y >= 0.25 && y < 0.75) != (band == 1)) continue;
            for (int i = 0; i < m; ++i) {
                double x = (i + 0.5) * h;
                pos.insert(pos.end(), {x, y});
                d.push_back(h);
                vel.insert(vel.end(), {-std::cos(2 * pi * x) * std::sin(2 * pi * y),
                                       std::sin(2 * pi * x) * std::cos(2 * pi * y)});
            }
        }
    }
    mrisph::Solver solver = [&] {
        mrisph::Particles particles;
        particles.add(pos, d);
        particles.set_periodic({0, 0}, {1, 1});
        return mrisph::Solver(particles);  // the solver holds its own copy
    }();
    solver.set_field(MRISPH_FIELD_VELOCITY, vel);
    const double dt = 0.15 * 0.0125;
    require(solver.advance_fixed(5 * dt, dt).steps == 5, "not 5 steps");
    std::vector<double> u = solver.field(MRISPH_FIELD_VELOCITY);
    double e0 = 0, e1 = 0;
    for (std::size_t i = 0; i < d.size(); ++i) {
        double v = d[i] * d[i];
        e0 += v * (vel[2 * i] * vel[2 * i] + vel[2 * i + 1] * vel[2 * i + 1]);
        e1 += v * (u[2 * i] * u[2 * i] + u[2 * i + 1] * u[2 * i + 1]);
    }
    std::printf("C++ 2-D: Laplacian exact; Taylor-Green energy ratio after 5 steps %.6f\n", e1 / e0);
    // Measured 0.999582 (a loss of 4.2e-4); bound 1e-3.
    require(std::fabs(e1 / e0 - 1.0) <= 1e-3, "2-D energy ratio off");
    // Errors surface as exceptions carrying the library's status and message.
    try {
        solver.set_mr_mode(42);
        throw std::runtime_error("a wrong MR mode was accepted");
    } catch (const mrisph::Error &e) {
        require(e.status() == MRISPH_ERROR_INVALID_ARGUMENT, "a wrong MR mode gave another status");
        std::printf("expected error: %s\n", e.what());
    }
}

// 3. The Hessian of x^2 + 2y^2 + 3z^2 + xy + 2xz + 3yz is (2, 4, 6, 1, 2, 3) in the order xx,
// yy, zz, xy, xz, yz: exact on a 10 x 10 x 10 lattice.
void hessian_3d() {
    mrisph::Particles p(3);
    require(p.dim() == 3, "not a 3-D set");
    p.add_block(MRISPH_KIND_FLUID, {0, 0, 0}, {1, 1, 1}, 0.1);
    std::vector<double> pos = p.positions(), phi;
    require(pos.size() == 3 * 1000, "3-D positions are not 3 values per particle");
    for (std::size_t i = 0; i < 1000; ++i) {
        double x = pos[3 * i], y = pos[3 * i + 1], z = pos[3 * i + 2];
        phi.push_back(x * x + 2 * y * y + 3 * z * z + x * y + 2 * x * z + 3 * y * z);
    }
    std::vector<double> hess = p.hessian(MRISPH_MR_VARIABLE, phi);
    require(hess.size() == 6 * 1000, "a 3-D Hessian is not 6 values per particle");
    const double exact[6] = {2, 4, 6, 1, 2, 3};
    double worst = 0;
    for (std::size_t i = 0; i < 1000; ++i)
        for (int k = 0; k < 6; ++k) worst = std::fmax(worst, std::fabs(hess[6 * i + k] - exact[k]));
    std::printf("C++ 3-D: Hessian of a quadratic, largest error %.3e\n", worst);
    require(worst <= 1e-8, "3-D Hessian not exact");
    require(p.gradient(MRISPH_MR_VARIABLE, MRISPH_OPERATOR_HIGH_ORDER, phi).size() == 3 * 1000,
            "a 3-D gradient is not 3 values per particle");
}

// 4. The Taylor-Green vortex extruded along z: 24 x 24 x 8 particles (d = 1/24) in the box
// [0, 1)^2 x [0, 1/3) periodic along x, y and z, nu = 1e-3, five hybrid-mode steps.
void taylor_green_3d(const std::string &checkpoint) {
    const double d = 1.0 / 24, nu = 1e-3, dt = 0.15 * d;
    mrisph::Particles particles(3);
    particles.add_block(MRISPH_KIND_FLUID, {0, 0, 0}, {1, 1, 8 * d}, d);
    particles.set_periodic({0, 0, 0}, {1, 1, 8 * d});
    particles.set_threads(2);
    mrisph::Solver solver(particles);
    require(solver.dim() == 3, "the solver is not 3-D");
    solver.set_parameter(MRISPH_PARAM_DENSITY, 1000);
    solver.set_parameter(MRISPH_PARAM_VISCOSITY, nu);
    std::vector<double> pos = solver.field(MRISPH_FIELD_POSITION), vel(pos.size());
    const std::size_t n = pos.size() / 3;
    for (std::size_t i = 0; i < n; ++i) {
        double x = pos[3 * i], y = pos[3 * i + 1];
        vel[3 * i] = -std::cos(2 * pi * x) * std::sin(2 * pi * y);
        vel[3 * i + 1] = std::sin(2 * pi * x) * std::cos(2 * pi * y);
        vel[3 * i + 2] = 0;
    }
    try {
        solver.set_field(MRISPH_FIELD_VELOCITY, std::vector<double>(2 * n));
        throw std::runtime_error("a 2-wide velocity was accepted by a 3-D solver");
    } catch (const mrisph::Error &e) {
        require(e.status() == MRISPH_ERROR_BUFFER_SIZE, "a 2-wide velocity gave another status");
    }
    solver.set_field(MRISPH_FIELD_VELOCITY, vel);
    require(solver.advance_fixed(5 * dt, dt).steps == 5, "not 5 steps");
    const double t = solver.time();
    pos = solver.field(MRISPH_FIELD_POSITION);
    std::vector<double> u = solver.field(MRISPH_FIELD_VELOCITY);
    double ek = 0, ek0 = 0, w_max = 0;
    for (std::size_t i = 0; i < n; ++i) {
        ek += u[3 * i] * u[3 * i] + u[3 * i + 1] * u[3 * i + 1] + u[3 * i + 2] * u[3 * i + 2];
        double ue = -std::cos(2 * pi * pos[3 * i]) * std::sin(2 * pi * pos[3 * i + 1]);
        double ve = std::sin(2 * pi * pos[3 * i]) * std::cos(2 * pi * pos[3 * i + 1]);
        ek0 += ue * ue + ve * ve;  // the exact energy at t, over exp(-16 pi^2 nu t)
        w_max = std::fmax(w_max, std::fabs(u[3 * i + 2]));
    }
    const double ratio = ek / (ek0 * std::exp(-16 * pi * pi * nu * t));
    std::printf("C++ 3-D: Taylor-Green %zu particles, t = %.4f s: E_k / E_k,exact %.6f, max |w| / U %.3e\n", n, t,
                ratio, w_max);
    // Measured: ratio 0.995783 (4.2e-3 below the exact decay 0.99508), max |w| 4.4e-11; bounds
    // 6e-3 and 1e-3 U.
    require(w_max <= 1e-3, "3-D |w| above 1e-3 U");
    require(std::fabs(ratio - 1) <= 6e-3, "3-D energy ratio off");
    // A checkpoint loads back as 3-D with the same fields, and is refused as 2-D.
    solver.save(checkpoint);
    mrisph::Solver loaded = mrisph::Solver::load(checkpoint, 3);
    require(loaded.dim() == 3, "the checkpoint did not load as 3-D");
    require(loaded.field(MRISPH_FIELD_VELOCITY) == u && loaded.field(MRISPH_FIELD_POSITION) == pos,
            "the loaded fields differ");
    try {
        mrisph::Solver::load(checkpoint, 2);
        throw std::runtime_error("the 3-D checkpoint loaded as 2-D");
    } catch (const mrisph::Error &e) {
        require(e.status() == MRISPH_ERROR_CHECKPOINT, "loading as 2-D gave another status");
        std::printf("expected error: %s\n", e.what());
    }
    std::remove(checkpoint.c_str());
}

}  // namespace

int main(int argc, char **argv) try {
    laplacian_2d();
    taylor_green_2d();
    hessian_3d();
    taylor_green_3d(std::string(argc > 1 ? argv[1] : ".") + "/taylor_green_cxx_3d.ckpt");
    return 0;
} catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
}
