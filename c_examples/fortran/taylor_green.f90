! The Taylor-Green vortex from Fortran (docs/method.md, "Benchmark 2"): resolution scale 0.4 (4,000
! particles on the band layout), 10 steps of the hybrid mode, checked against the exact solution;
! then a wrong MR mode must give MRISPH_ERROR_INVALID_ARGUMENT and a message that says so. The
! steps are mrisph_solver_advance's, with a fixed dt and a Fortran function called after each.

! The host function mrisph_solver_advance calls after every step: counts the steps in the
! integer(c_int) that user_data points to and checks the solver's time advances.
module taylor_green_steps
  use, intrinsic :: iso_c_binding
  use mrisph
  implicit none
  real(c_double), save :: last_time = 0
contains
  integer(c_int) function count_step(solver, user_data) bind(c)
    type(c_ptr), value :: solver, user_data
    integer(c_int), pointer :: calls
    real(c_double) :: t
    call c_f_pointer(user_data, calls)
    calls = calls + 1
    count_step = 0
    if (mrisph_solver_time(solver, t) /= MRISPH_OK .or. .not. t > last_time) count_step = 1
    last_time = t
  end function count_step
end module taylor_green_steps

program taylor_green_fortran
  use, intrinsic :: iso_c_binding
  use mrisph
  use taylor_green_steps
  implicit none
  real(c_double), parameter :: pi = 3.14159265358979323846d0, rho0 = 1000d0, nu = 1d-6
  real(c_double), parameter :: d_large = 0.025d0, d_small = 0.0125d0, dt = 0.15d0 * d_small
  integer, parameter :: steps = 10
  real(c_double), allocatable :: pos(:), d(:), vel(:), p(:)
  type(c_ptr) :: particles, solver
  type(mrisph_stats) :: stats
  type(mrisph_advance_options) :: options
  type(mrisph_advance_report) :: report
  integer(c_int), target :: calls = 0
  integer(c_size_t) :: n, i
  integer :: status
  real(c_double) :: t, ek, ek_exact, e2, x2, pe, pe_mean, p_mean, vol, v, ue, ve, x, y

  call band_layout(pos, d)
  n = size(d, kind=c_size_t)
  call check(mrisph_particles_create(particles), 'mrisph_particles_create')
  call check(mrisph_particles_add(particles, n, pos, d), 'mrisph_particles_add')
  call check(mrisph_particles_set_periodic(particles, 0d0, 0d0, 1d0, 1d0), 'set_periodic')
  call check(mrisph_particles_set_threads(particles, 2_c_size_t), 'set_threads')
  call check(mrisph_solver_create(particles, solver), 'mrisph_solver_create')
  call mrisph_particles_destroy(particles)
  call check(mrisph_solver_set_mr_mode(solver, MRISPH_MR_HYBRID), 'set_mr_mode')
  call check(mrisph_solver_set_parameter(solver, MRISPH_PARAM_DENSITY, rho0), 'density')
  call check(mrisph_solver_set_parameter(solver, MRISPH_PARAM_VISCOSITY, nu), 'viscosity')

  allocate(vel(2 * n), p(n))
  do i = 1, n
    call exact_velocity(pos(2 * i - 1), pos(2 * i), 0d0, vel(2 * i - 1), vel(2 * i))
  end do
  call check(mrisph_solver_set_field(solver, MRISPH_FIELD_VELOCITY, vel, 2 * n), 'set velocity')
  ! Fixed steps of dt to steps * dt, no retry, count_step after each.
  options%size = c_sizeof(options)
  call check(mrisph_advance_options_default(options), 'mrisph_advance_options_default')
  options%fixed_dt = dt
  options%max_retries = 0
  options%on_step = c_funloc(count_step)
  options%user_data = c_loc(calls)
  report%size = c_sizeof(report)
  call check(mrisph_solver_advance(solver, steps * dt, options, report), 'mrisph_solver_advance')
  if (report%stop /= MRISPH_STOP_REACHED_END) error stop 'the run did not reach its end time'
  if (report%steps /= steps .or. calls /= steps) error stop 'wrong step count from mrisph_solver_advance'
  call check(mrisph_solver_time(solver, t), 'mrisph_solver_time')
  call check(mrisph_solver_get_field(solver, MRISPH_FIELD_POSITION, pos, 2 * n), 'get position')
  call check(mrisph_solver_get_field(solver, MRISPH_FIELD_VELOCITY, vel, 2 * n), 'get velocity')
  call check(mrisph_solver_get_field(solver, MRISPH_FIELD_PRESSURE, p, n), 'get pressure')
  stats%size = c_sizeof(stats)
  call check(mrisph_solver_get_stats(solver, stats), 'mrisph_solver_get_stats')

  ! Figures of merit (volume weighted, pressure with its mean removed).
  ek = 0; ek_exact = 0; pe_mean = 0; p_mean = 0; vol = 0
  do i = 1, n
    x = modulo(pos(2 * i - 1), 1d0); y = modulo(pos(2 * i), 1d0); v = d(i)**2
    call exact_velocity(x, y, t, ue, ve)
    ek = ek + 0.5d0 * v * (vel(2 * i - 1)**2 + vel(2 * i)**2)
    ek_exact = ek_exact + 0.5d0 * v * (ue**2 + ve**2)
    pe_mean = pe_mean + v * exact_pressure(x, y, t)
    p_mean = p_mean + v * p(i)
    vol = vol + v
  end do
  pe_mean = pe_mean / vol; p_mean = p_mean / vol
  e2 = 0; x2 = 0
  do i = 1, n
    x = modulo(pos(2 * i - 1), 1d0); y = modulo(pos(2 * i), 1d0); v = d(i)**2
    pe = exact_pressure(x, y, t) - pe_mean
    e2 = e2 + v * (p(i) - p_mean - pe)**2
    x2 = x2 + v * pe**2
  end do
  print '(a, i0, a, f8.5, a, f9.6, a, es10.3, a, i0)', 'Fortran Taylor-Green: ', n, &
    ' particles, t = ', t, ' s, Ek ratio ', ek / ek_exact, ', pressure rel L2 ', sqrt(e2 / x2), &
    ', PPE iterations ', stats%total_ppe_iterations
  ! error stop exits with a failing status (a plain stop with a message exits with 0, which
  ! ctest would count as a pass). Measured: Ek ratio 0.999242 (bound 0.1 %), pressure rel L2
  ! 2.147e-2 (bound 3e-2).
  if (stats%steps /= steps) error stop 'wrong step count'
  if (abs(ek / ek_exact - 1d0) > 1d-3) error stop 'kinetic energy off by more than 0.1 %'
  if (sqrt(e2 / x2) > 3d-2) error stop 'pressure error above 3e-2'

  ! A wrong mode: a status and a message, and the solver still works.
  status = mrisph_solver_set_mr_mode(solver, 7_c_int)
  if (status /= MRISPH_ERROR_INVALID_ARGUMENT) error stop 'a wrong mode was not rejected'
  if (index(mrisph_last_error(), 'unknown MR mode 7') == 0) error stop 'the message does not name the mode'
  print '(a)', 'wrong mode rejected: ' // mrisph_last_error()
  call check(mrisph_solver_step(solver, dt), 'step after the rejected call')
  call mrisph_solver_destroy(solver)

contains

  subroutine check(status, what)
    integer(c_int), intent(in) :: status
    character(*), intent(in) :: what
    if (status /= MRISPH_OK) then
      print '(a)', what // ' failed: ' // mrisph_last_error()
      stop 2
    end if
  end subroutine check

  subroutine exact_velocity(x, y, t, u, v)
    real(c_double), intent(in) :: x, y, t
    real(c_double), intent(out) :: u, v
    real(c_double) :: e
    e = exp(-8d0 * pi**2 * nu * t)
    u = -e * cos(2 * pi * x) * sin(2 * pi * y)
    v = e * sin(2 * pi * x) * cos(2 * pi * y)
  end subroutine exact_velocity

  real(c_double) function exact_pressure(x, y, t)
    real(c_double), intent(in) :: x, y, t
    exact_pressure = -0.25d0 * rho0 * exp(-16d0 * pi**2 * nu * t) * (cos(4 * pi * x) + cos(4 * pi * y))
  end function exact_pressure

  ! Coarse particles (d_large) where y < 0.25 or y >= 0.75, fine ones (d_small) in between.
  subroutine band_layout(pos, d)
    real(c_double), allocatable, intent(out) :: pos(:), d(:)
    integer :: ml, ms, i, j, m, n, k
    real(c_double) :: xc, yc, h
    ml = nint(1 / d_large); ms = nint(1 / d_small)
    allocate(pos(2 * (ml * ml + ms * ms)), d(ml * ml + ms * ms))
    n = 0
    do k = 1, 2
      h = merge(d_large, d_small, k == 1); m = merge(ml, ms, k == 1)
      do j = 0, m - 1
        yc = (j + 0.5d0) * h
        if ((yc >= 0.25d0 .and. yc < 0.75d0) .neqv. (k == 2)) cycle
        do i = 0, m - 1
          xc = (i + 0.5d0) * h
          n = n + 1
          pos(2 * n - 1) = xc; pos(2 * n) = yc; d(n) = h
        end do
      end do
    end do
    pos = pos(1:2 * n); d = d(1:n)
  end subroutine band_layout

end program taylor_green_fortran
