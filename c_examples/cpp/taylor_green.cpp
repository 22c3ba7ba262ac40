// mrisph from C++17: RAII handles (std::unique_ptr with the destroy functions), errors as
// exceptions. Checks the high-order Laplacian of a quadratic on a jitter-free lattice (exact),
// then takes five hybrid-mode Taylor-Green steps at resolution 0.4 (mrisph_solver_advance with a
// fixed step) and checks the energy.
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrisph.h"

namespace mrisph {

struct ParticlesDeleter {
    void operator()(MrisphParticles *p) const noexcept { mrisph_particles_destroy(p); }
};
struct SolverDeleter {
    void operator()(MrisphSolver *s) const noexcept { mrisph_solver_destroy(s); }
};
using Particles = std::unique_ptr<MrisphParticles, ParticlesDeleter>;
using Solver = std::unique_ptr<MrisphSolver, SolverDeleter>;

// Throws the library's message when a call fails.
inline void check(int status, const char *what) {
    if (status != MRISPH_OK)
        throw std::runtime_error(std::string(what) + ": " + mrisph_status_name(status) + ": " +
                                 mrisph_last_error_message());
}

inline Particles make_particles(const std::vector<double> &pos, const std::vector<double> &d) {
    MrisphParticles *raw = nullptr;
    check(mrisph_particles_create(&raw), "mrisph_particles_create");
    Particles p(raw);
    check(mrisph_particles_add(p.get(), d.size(), pos.data(), d.data()), "mrisph_particles_add");
    return p;
}

inline Solver make_solver(const Particles &p) {
    MrisphSolver *raw = nullptr;
    check(mrisph_solver_create(p.get(), &raw), "mrisph_solver_create");
    return Solver(raw);
}

// Fixed steps of dt to t_end (the last one shortened to land on it), no retry; throws unless the
// run reached t_end. Returns the report.
inline MrisphAdvanceReport advance_fixed(const Solver &s, double t_end, double dt) {
    MrisphAdvanceOptions options{};
    options.size = sizeof options;
    check(mrisph_advance_options_default(&options), "mrisph_advance_options_default");
    options.fixed_dt = dt;
    options.max_retries = 0;
    MrisphAdvanceReport report{};
    report.size = sizeof report;
    check(mrisph_solver_advance(s.get(), t_end, &options, &report), "mrisph_solver_advance");
    if (report.stop != MRISPH_STOP_REACHED_END) throw std::runtime_error("the run stopped before its end time");
    return report;
}

}  // namespace mrisph

int main() try {
    constexpr double pi = 3.14159265358979323846;
    // 1. The Laplacian of x^2 + 3xy + 2y^2 is exactly 6.
    {
        std::vector<double> pos, d, phi;
        for (int j = 0; j < 30; ++j)
            for (int i = 0; i < 30; ++i) {
                double x = (i + 0.5) / 30.0, y = (j + 0.5) / 30.0;
                pos.insert(pos.end(), {x, y});
                d.push_back(1.0 / 30.0);
                phi.push_back(x * x + 3 * x * y + 2 * y * y);
            }
        auto p = mrisph::make_particles(pos, d);
        std::vector<double> lap(phi.size());
        mrisph::check(mrisph_laplacian(p.get(), MRISPH_MR_VARIABLE, MRISPH_OPERATOR_HIGH_ORDER, phi.data(),
                                       phi.size(), lap.data(), lap.size()),
                      "mrisph_laplacian");
        for (double v : lap)
            if (std::fabs(v - 6.0) > 1e-9) throw std::runtime_error("Laplacian not exact: " + std::to_string(v));
    }
    // 2. Five Taylor-Green steps in hybrid mode (resolution 0.4: 4,000 particles).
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
    auto particles = mrisph::make_particles(pos, d);
    mrisph::check(mrisph_particles_set_periodic(particles.get(), 0, 0, 1, 1), "set_periodic");
    auto solver = mrisph::make_solver(particles);
    particles.reset();  // the solver holds its own copy
    mrisph::check(mrisph_solver_set_field(solver.get(), MRISPH_FIELD_VELOCITY, vel.data(), vel.size()), "set velocity");
    const double dt = 0.15 * 0.0125;
    if (mrisph::advance_fixed(solver, 5 * dt, dt).steps != 5) throw std::runtime_error("not 5 steps");
    std::vector<double> u(vel.size());
    mrisph::check(mrisph_solver_get_field(solver.get(), MRISPH_FIELD_VELOCITY, u.data(), u.size()), "get velocity");
    double e0 = 0, e1 = 0;
    for (std::size_t i = 0; i < d.size(); ++i) {
        double v = d[i] * d[i];
        e0 += v * (vel[2 * i] * vel[2 * i] + vel[2 * i + 1] * vel[2 * i + 1]);
        e1 += v * (u[2 * i] * u[2 * i] + u[2 * i + 1] * u[2 * i + 1]);
    }
    std::printf("C++: Laplacian exact; Taylor-Green energy ratio after 5 steps %.6f\n", e1 / e0);
    // Measured 0.999582 (a loss of 4.2e-4); bound 1e-3.
    if (std::fabs(e1 / e0 - 1.0) > 1e-3) throw std::runtime_error("energy ratio off");
    // 3. Errors surface as exceptions carrying the library's message.
    try {
        mrisph::check(mrisph_solver_set_mr_mode(solver.get(), 42), "mrisph_solver_set_mr_mode");
        return 1;
    } catch (const std::runtime_error &e) {
        std::printf("expected error: %s\n", e.what());
    }
    return 0;
} catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
}
