! The Taylor-Green vortex from Fortran (docs/method.md, "Benchmark 2"): resolution scale 0.4 (4,000
! particles on the band layout), 10 steps of the hybrid mode, checked against the exact solution;
! then a wrong MR mode must give MRISPH_ERROR_INVALID_ARGUMENT and a message that says so. The
! steps are mrisph_solver_advance's, with a fixed dt and a Fortran function called after each.
! Then the same vortex extruded along z in a 3-D box (mrisph_particles_create_dim), checked for w
! and the energy's decay.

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

  call extruded_3d()

contains

  ! The Taylor-Green vortex extruded along z through the 3-D functions: a 20 x 20 x 8 fluid box
  ! (d = 0.05) periodic along x, y and z, nu = 1e-2, five steps of mrisph_solver_step; w must stay
  ! below 1e-3 U and the kinetic energy follow exp(-16 pi^2 nu t).
  subroutine extruded_3d()
    real(c_double), parameter :: h = 0.05d0, lz = 8 * h, nu3 = 1d-2, dt3 = 0.15d0 * h
    integer, parameter :: steps3 = 5
    real(c_double), allocatable :: x3(:), u3(:)
    type(c_ptr) :: set3, solver3
    integer(c_size_t) :: n3, len3, k
    integer(c_int) :: dim
    integer :: step
    real(c_double) :: t3, e, e_exact, w_max, ue, ve

    call check(mrisph_particles_create_dim(3_c_int, set3), 'mrisph_particles_create_dim')
    call check(mrisph_particles_dim(set3, dim), 'mrisph_particles_dim')
    if (dim /= 3) error stop 'the set is not 3-D'
    call check(mrisph_particles_add_block_3d(set3, MRISPH_KIND_FLUID, 0d0, 0d0, 0d0, 1d0, 1d0, lz, h), &
      'mrisph_particles_add_block_3d')
    call check(mrisph_particles_set_periodic_axes_3d(set3, 1_c_int, 1_c_int, 1_c_int, 0d0, 0d0, 0d0, 1d0, 1d0, lz), &
      'mrisph_particles_set_periodic_axes_3d')
    ! A 2-D function on the 3-D set is refused and names the 3-D one.
    if (mrisph_particles_set_periodic(set3, 0d0, 0d0, 1d0, 1d0) /= MRISPH_ERROR_UNSUPPORTED) &
      error stop 'a 2-D call on a 3-D set was not refused'
    if (index(mrisph_last_error(), 'mrisph_particles_set_periodic_3d') == 0) &
      error stop 'the refusal does not name the 3-D function'
    call check(mrisph_particles_set_threads(set3, 2_c_size_t), 'set_threads')
    call check(mrisph_particles_len(set3, n3), 'mrisph_particles_len')
    allocate(x3(3 * n3), u3(3 * n3))
    call check(mrisph_particles_get_positions(set3, x3, 3 * n3), 'mrisph_particles_get_positions')
    call check(mrisph_solver_create(set3, solver3), 'mrisph_solver_create (3-D)')
    call mrisph_particles_destroy(set3)
    call check(mrisph_solver_dim(solver3, dim), 'mrisph_solver_dim')
    if (dim /= 3) error stop 'the solver is not 3-D'
    call check(mrisph_solver_field_len(solver3, MRISPH_FIELD_VELOCITY, len3), 'mrisph_solver_field_len')
    if (len3 /= 3 * n3) error stop 'a 3-D velocity is not 3 values per particle'
    call check(mrisph_solver_set_parameter(solver3, MRISPH_PARAM_DENSITY, rho0), 'density')
    call check(mrisph_solver_set_parameter(solver3, MRISPH_PARAM_VISCOSITY, nu3), 'viscosity')
    do k = 1, n3
      u3(3 * k - 2) = -cos(2 * pi * x3(3 * k - 2)) * sin(2 * pi * x3(3 * k - 1))
      u3(3 * k - 1) = sin(2 * pi * x3(3 * k - 2)) * cos(2 * pi * x3(3 * k - 1))
      u3(3 * k) = 0
    end do
    call check(mrisph_solver_set_field(solver3, MRISPH_FIELD_VELOCITY, u3, 3 * n3), 'set velocity (3-D)')
    do step = 1, steps3
      call check(mrisph_solver_step(solver3, dt3), 'mrisph_solver_step (3-D)')
    end do
    call check(mrisph_solver_time(solver3, t3), 'mrisph_solver_time (3-D)')
    call check(mrisph_solver_get_field(solver3, MRISPH_FIELD_POSITION, x3, 3 * n3), 'get position (3-D)')
    call check(mrisph_solver_get_field(solver3, MRISPH_FIELD_VELOCITY, u3, 3 * n3), 'get velocity (3-D)')
    e = 0; e_exact = 0; w_max = 0
    do k = 1, n3
      ue = -exp(-8 * pi**2 * nu3 * t3) * cos(2 * pi * x3(3 * k - 2)) * sin(2 * pi * x3(3 * k - 1))
      ve = exp(-8 * pi**2 * nu3 * t3) * sin(2 * pi * x3(3 * k - 2)) * cos(2 * pi * x3(3 * k - 1))
      e = e + u3(3 * k - 2)**2 + u3(3 * k - 1)**2 + u3(3 * k)**2
      e_exact = e_exact + ue**2 + ve**2
      w_max = max(w_max, abs(u3(3 * k)))
    end do
    print '(a, i0, a, f7.4, a, f9.6, a, f9.6, a, es10.3)', 'Fortran 3-D Taylor-Green: ', n3, ' particles, t = ', t3, &
      ' s, Ek ratio ', e / e_exact, ' (exact decay ', exp(-16 * pi**2 * nu3 * t3), '), max |w| ', w_max
    ! Measured: Ek ratio 0.995123 (4.9e-3 below the exact decay 0.9425; bound 7e-3), max |w|
    ! 6.2e-11 (bound 1e-3 U).
    if (w_max > 1d-3) error stop '3-D: |w| above 1e-3 U'
    if (abs(e / e_exact - 1d0) > 7d-3) error stop '3-D: kinetic energy off the exact decay'
    call mrisph_solver_destroy(solver3)
  end subroutine extruded_3d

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
