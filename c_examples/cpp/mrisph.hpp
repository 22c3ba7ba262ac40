// A C++17 wrapper over the mrisph C ABI (include/mrisph.h): RAII handles (std::unique_ptr with
// the destroy functions), statuses as exceptions carrying the library's message, std::vector
// buffers sized from the handle's dimension D (2 or 3, chosen at construction: D values per
// particle for points and vectors, D (D + 1) / 2 for a Hessian). Header only; used by
// c_examples/cpp/taylor_green.cpp.
#ifndef MRISPH_HPP
#define MRISPH_HPP

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "mrisph.h"

namespace mrisph {

/// A failed call: the status (an MRISPH_ERROR_* code) and the library's message.
class Error : public std::runtime_error {
public:
    Error(int status, const std::string &what)
        : std::runtime_error(what + ": " + mrisph_status_name(status) + ": " + mrisph_last_error_message()),
          status_(status) {}
    /// The MRISPH_ERROR_* code of the call.
    int status() const noexcept { return status_; }

private:
    int status_;
};

/// Throws mrisph::Error when `status` is not MRISPH_OK.
inline void check(int status, const char *what) {
    if (status != MRISPH_OK) throw Error(status, what);
}

struct ParticlesDeleter {
    void operator()(MrisphParticles *p) const noexcept { mrisph_particles_destroy(p); }
};
struct SolverDeleter {
    void operator()(MrisphSolver *s) const noexcept { mrisph_solver_destroy(s); }
};

/// A particle set of dimension 2 or 3.
class Particles {
public:
    /// An empty, non-periodic set of dimension `dim` (mrisph_particles_create_dim).
    explicit Particles(int dim = 2) : dim_(dim) {
        MrisphParticles *raw = nullptr;
        check(mrisph_particles_create_dim(dim, &raw), "mrisph_particles_create_dim");
        handle_.reset(raw);
        int stored = 0;
        check(mrisph_particles_dim(raw, &stored), "mrisph_particles_dim");
        if (stored != dim) throw std::logic_error("mrisph_particles_dim disagrees with the dimension asked for");
    }

    /// The dimension D.
    int dim() const noexcept { return dim_; }
    /// The raw handle, for calls this wrapper does not cover.
    MrisphParticles *get() const noexcept { return handle_.get(); }

    /// The number of particles.
    std::size_t size() const {
        std::size_t n = 0;
        check(mrisph_particles_len(get(), &n), "mrisph_particles_len");
        return n;
    }

    /// Appends particles of one kind: `positions` D values per particle, `spacing` one.
    void add(const std::vector<double> &positions, const std::vector<double> &spacing,
             int kind = MRISPH_KIND_FLUID) {
        if (positions.size() != width() * spacing.size())
            throw std::invalid_argument("positions must hold D values per spacing");
        check(mrisph_particles_add_kind(get(), kind, spacing.size(), positions.data(), spacing.data()),
              "mrisph_particles_add_kind");
    }

    /// Appends a block [lo, hi) (D corners each) of one kind and spacing d, one particle per
    /// lattice cell (mrisph_particles_add_block or mrisph_particles_add_block_3d).
    void add_block(int kind, const std::vector<double> &lo, const std::vector<double> &hi, double d) {
        corners(lo, hi);
        if (dim_ == 2)
            check(mrisph_particles_add_block(get(), kind, lo[0], lo[1], hi[0], hi[1], d), "mrisph_particles_add_block");
        else
            check(mrisph_particles_add_block_3d(get(), kind, lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], d),
                  "mrisph_particles_add_block_3d");
    }

    /// Appends the walls of an open-topped tank whose inside is [lo, hi): `layers` layers of
    /// spacing d (mrisph_particles_add_tank_walls or mrisph_particles_add_tank_walls_3d).
    void add_tank_walls(const std::vector<double> &lo, const std::vector<double> &hi, double d, std::size_t layers) {
        corners(lo, hi);
        if (dim_ == 2)
            check(mrisph_particles_add_tank_walls(get(), lo[0], lo[1], hi[0], hi[1], d, layers),
                  "mrisph_particles_add_tank_walls");
        else
            check(mrisph_particles_add_tank_walls_3d(get(), lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], d, layers),
                  "mrisph_particles_add_tank_walls_3d");
    }

    /// Periodic along every axis on the box [lo, hi) (mrisph_particles_set_periodic or
    /// mrisph_particles_set_periodic_3d).
    void set_periodic(const std::vector<double> &lo, const std::vector<double> &hi) {
        corners(lo, hi);
        if (dim_ == 2)
            check(mrisph_particles_set_periodic(get(), lo[0], lo[1], hi[0], hi[1]), "mrisph_particles_set_periodic");
        else
            check(mrisph_particles_set_periodic_3d(get(), lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]),
                  "mrisph_particles_set_periodic_3d");
    }

    /// Periodic along the axes whose flag is set (D flags) on the box [lo, hi); no flag set
    /// makes the set non-periodic (mrisph_particles_set_periodic_axes or _axes_3d).
    void set_periodic_axes(const std::vector<bool> &axes, const std::vector<double> &lo, const std::vector<double> &hi) {
        corners(lo, hi);
        if (axes.size() != width()) throw std::invalid_argument("one periodic flag per axis");
        if (dim_ == 2)
            check(mrisph_particles_set_periodic_axes(get(), axes[0], axes[1], lo[0], lo[1], hi[0], hi[1]),
                  "mrisph_particles_set_periodic_axes");
        else
            check(mrisph_particles_set_periodic_axes_3d(get(), axes[0], axes[1], axes[2], lo[0], lo[1], lo[2], hi[0],
                                                         hi[1], hi[2]),
                  "mrisph_particles_set_periodic_axes_3d");
    }

    /// The worker threads of the set's operators (0: every core).
    void set_threads(std::size_t threads) { check(mrisph_particles_set_threads(get(), threads), "mrisph_particles_set_threads"); }

    /// The positions, D values per particle (wrapped into a periodic box).
    std::vector<double> positions() const {
        std::vector<double> out(width() * size());
        check(mrisph_particles_get_positions(get(), out.data(), out.size()), "mrisph_particles_get_positions");
        return out;
    }

    /// The gradient of `phi` (one value per particle): D values per particle.
    std::vector<double> gradient(int mr_mode, int order, const std::vector<double> &phi) const {
        std::vector<double> out(width() * phi.size());
        check(mrisph_gradient(get(), mr_mode, order, phi.data(), phi.size(), out.data(), out.size()), "mrisph_gradient");
        return out;
    }

    /// The Laplacian of `phi`: one value per particle.
    std::vector<double> laplacian(int mr_mode, int order, const std::vector<double> &phi) const {
        std::vector<double> out(phi.size());
        check(mrisph_laplacian(get(), mr_mode, order, phi.data(), phi.size(), out.data(), out.size()), "mrisph_laplacian");
        return out;
    }

    /// The Hessian of `phi` (high order): D (D + 1) / 2 values per particle, in 2-D xx, xy, yy,
    /// in 3-D xx, yy, zz, xy, xz, yz.
    std::vector<double> hessian(int mr_mode, const std::vector<double> &phi) const {
        std::vector<double> out(width() * (width() + 1) / 2 * phi.size());
        check(mrisph_hessian(get(), mr_mode, MRISPH_OPERATOR_HIGH_ORDER, phi.data(), phi.size(), out.data(),
                             out.size()),
              "mrisph_hessian");
        return out;
    }

private:
    std::size_t width() const noexcept { return static_cast<std::size_t>(dim_); }
    void corners(const std::vector<double> &lo, const std::vector<double> &hi) const {
        if (lo.size() != width() || hi.size() != width()) throw std::invalid_argument("a corner has D coordinates");
    }

    int dim_;
    std::unique_ptr<MrisphParticles, ParticlesDeleter> handle_;
};

/// A solver over a copy of a particle set (its dimension is the set's).
class Solver {
public:
    /// A solver over a copy of `particles` (mrisph_solver_create).
    explicit Solver(const Particles &particles) {
        MrisphSolver *raw = nullptr;
        check(mrisph_solver_create(particles.get(), &raw), "mrisph_solver_create");
        adopt(raw);
    }

    /// A solver from a checkpoint: `dim` 0 takes the file's dimension (mrisph_solver_load), 2
    /// or 3 refuses a file of the other (mrisph_solver_load_dim).
    static Solver load(const std::string &path, int dim = 0) {
        MrisphSolver *raw = nullptr;
        if (dim == 0)
            check(mrisph_solver_load(path.c_str(), &raw), "mrisph_solver_load");
        else
            check(mrisph_solver_load_dim(path.c_str(), dim, &raw), "mrisph_solver_load_dim");
        return Solver(raw);
    }

    /// The dimension D.
    int dim() const noexcept { return dim_; }
    /// The raw handle, for calls this wrapper does not cover.
    MrisphSolver *get() const noexcept { return handle_.get(); }

    /// The MR mode (MRISPH_MR_*).
    void set_mr_mode(int mode) { check(mrisph_solver_set_mr_mode(get(), mode), "mrisph_solver_set_mr_mode"); }
    /// One MRISPH_PARAM_* parameter.
    void set_parameter(int parameter, double value) {
        check(mrisph_solver_set_parameter(get(), parameter, value), "mrisph_solver_set_parameter");
    }
    /// One MRISPH_PARAM_* parameter's value.
    double parameter(int parameter) const {
        double value = 0;
        check(mrisph_solver_get_parameter(get(), parameter, &value), "mrisph_solver_get_parameter");
        return value;
    }

    /// A field (MRISPH_FIELD_*): D values per particle for positions and velocities, one for
    /// the others.
    std::vector<double> field(int field) const {
        std::size_t len = 0;
        check(mrisph_solver_field_len(get(), field, &len), "mrisph_solver_field_len");
        std::vector<double> out(len);
        check(mrisph_solver_get_field(get(), field, out.data(), out.size()), "mrisph_solver_get_field");
        return out;
    }
    /// Sets a field (its length must be the field's).
    void set_field(int field, const std::vector<double> &values) {
        check(mrisph_solver_set_field(get(), field, values.data(), values.size()), "mrisph_solver_set_field");
    }

    /// One step of dt.
    void step(double dt) { check(mrisph_solver_step(get(), dt), "mrisph_solver_step"); }

    /// Fixed steps of dt to t_end (the last one shortened to land on it), no retry; throws
    /// unless the run reached t_end. Returns the report.
    MrisphAdvanceReport advance_fixed(double t_end, double dt) {
        MrisphAdvanceOptions options{};
        options.size = sizeof options;
        check(mrisph_advance_options_default(&options), "mrisph_advance_options_default");
        options.fixed_dt = dt;
        options.max_retries = 0;
        MrisphAdvanceReport report{};
        report.size = sizeof report;
        check(mrisph_solver_advance(get(), t_end, &options, &report), "mrisph_solver_advance");
        if (report.stop != MRISPH_STOP_REACHED_END) throw std::runtime_error("the run stopped before its end time");
        return report;
    }

    /// The simulated time.
    double time() const {
        double t = 0;
        check(mrisph_solver_time(get(), &t), "mrisph_solver_time");
        return t;
    }
    /// The statistics.
    MrisphStats stats() const {
        MrisphStats s{};
        s.size = sizeof s;
        check(mrisph_solver_get_stats(get(), &s), "mrisph_solver_get_stats");
        return s;
    }
    /// Saves a checkpoint (mrisph_solver_save).
    void save(const std::string &path) const { check(mrisph_solver_save(get(), path.c_str()), "mrisph_solver_save"); }

private:
    explicit Solver(MrisphSolver *raw) { adopt(raw); }
    void adopt(MrisphSolver *raw) {
        handle_.reset(raw);
        check(mrisph_solver_dim(raw, &dim_), "mrisph_solver_dim");
    }

    int dim_ = 0;
    std::unique_ptr<MrisphSolver, SolverDeleter> handle_;
};

}  // namespace mrisph

#endif  // MRISPH_HPP
