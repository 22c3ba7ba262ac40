! mrisph: Fortran 2003 bindings (iso_c_binding) for the C ABI in mrisph.h.
!
! Handles are type(c_ptr); every by-value argument carries `value`; lengths are c_size_t.
! Strings go in as trim(s)//c_null_char; mrisph_last_error() returns the calling thread's last
! failure as a Fortran string. Arrays of points and vectors carry D values per particle, D the
! dimension chosen at creation (mrisph_particles_create_dim; 2 for mrisph_particles_create), a
! Hessian D (D + 1) / 2 (2-D: xx, xy, yy; 3-D: xx, yy, zz, xy, xz, yz). Every MRISPH_* constant
! of the header is here with the same value (a test in the mrisph repository checks both lists
! against the header).
!
! Use: compile this file with your code (gfortran -c mrisph.f90) and link -lmrisph.
module mrisph
  use, intrinsic :: iso_c_binding
  implicit none

  integer(c_int), parameter, public :: MRISPH_VERSION_MAJOR = 0
  integer(c_int), parameter, public :: MRISPH_VERSION_MINOR = 4
  integer(c_int), parameter, public :: MRISPH_VERSION_PATCH = 0
  integer(c_int), parameter, public :: MRISPH_ABI_VERSION = 4
  integer(c_int), parameter, public :: MRISPH_OK = 0
  integer(c_int), parameter, public :: MRISPH_ERROR_NULL_POINTER = 1
  integer(c_int), parameter, public :: MRISPH_ERROR_INVALID_ARGUMENT = 2
  integer(c_int), parameter, public :: MRISPH_ERROR_BUFFER_SIZE = 3
  integer(c_int), parameter, public :: MRISPH_ERROR_INTERNAL = 4
  integer(c_int), parameter, public :: MRISPH_ERROR_SOLVER = 5
  integer(c_int), parameter, public :: MRISPH_ERROR_NON_FINITE = 6
  integer(c_int), parameter, public :: MRISPH_ERROR_IO = 7
  integer(c_int), parameter, public :: MRISPH_ERROR_INVALID_HANDLE = 8
  integer(c_int), parameter, public :: MRISPH_ERROR_TIME_STEP = 9
  integer(c_int), parameter, public :: MRISPH_ERROR_DEFICIENT_STENCILS = 10
  integer(c_int), parameter, public :: MRISPH_ERROR_PPE_DIVERGED = 11
  integer(c_int), parameter, public :: MRISPH_ERROR_CHECKPOINT = 12
  integer(c_int), parameter, public :: MRISPH_ERROR_UNSUPPORTED = 13
  integer(c_int), parameter, public :: MRISPH_ERROR_LEFT_DOMAIN = 14
  integer(c_int), parameter, public :: MRISPH_ERROR_ABI_MISMATCH = 15
  integer(c_int), parameter, public :: MRISPH_KIND_FLUID = 0
  integer(c_int), parameter, public :: MRISPH_KIND_WALL = 1
  integer(c_int), parameter, public :: MRISPH_MR_FIXED = 0
  integer(c_int), parameter, public :: MRISPH_MR_VARIABLE = 1
  integer(c_int), parameter, public :: MRISPH_MR_HYBRID = 2
  integer(c_int), parameter, public :: MRISPH_OPERATOR_ZEROTH_ORDER = 0
  integer(c_int), parameter, public :: MRISPH_OPERATOR_HIGH_ORDER = 1
  integer(c_int), parameter, public :: MRISPH_PARAM_DENSITY = 0
  integer(c_int), parameter, public :: MRISPH_PARAM_VISCOSITY = 1
  integer(c_int), parameter, public :: MRISPH_PARAM_GRAVITY_X = 2
  integer(c_int), parameter, public :: MRISPH_PARAM_GRAVITY_Y = 3
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_TOLERANCE = 4
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_MAX_ITERATIONS = 5
  integer(c_int), parameter, public :: MRISPH_PARAM_SHIFTING_COEFFICIENT = 6
  integer(c_int), parameter, public :: MRISPH_PARAM_SMOOTHING_RATIO = 7
  integer(c_int), parameter, public :: MRISPH_PARAM_SHIFTING_OWN_SCALE = 8
  integer(c_int), parameter, public :: MRISPH_PARAM_SHIFTING_SMOOTHING = 9
  integer(c_int), parameter, public :: MRISPH_PARAM_SOURCE_SMOOTHING = 10
  integer(c_int), parameter, public :: MRISPH_PARAM_SOURCE_FORM = 11
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_SOLVER = 12
  integer(c_int), parameter, public :: MRISPH_PARAM_TAYLOR_WEIGHT = 13
  integer(c_int), parameter, public :: MRISPH_PARAM_MAX_CONDITION = 14
  integer(c_int), parameter, public :: MRISPH_PARAM_SHIFTING_LIMIT = 15
  integer(c_int), parameter, public :: MRISPH_PARAM_MAX_CFL = 16
  integer(c_int), parameter, public :: MRISPH_PARAM_MAX_FALLBACK_FRACTION = 17
  integer(c_int), parameter, public :: MRISPH_PARAM_SEPARATION_COEFFICIENT = 18
  integer(c_int), parameter, public :: MRISPH_PARAM_SEPARATION_THRESHOLD = 19
  integer(c_int), parameter, public :: MRISPH_PARAM_HYPERVISCOSITY = 20
  integer(c_int), parameter, public :: MRISPH_PARAM_ANTI_CLUMPING_WEIGHT = 21
  integer(c_int), parameter, public :: MRISPH_PARAM_ANTI_CLUMPING_EXPONENT = 22
  integer(c_int), parameter, public :: MRISPH_PARAM_SHIFTING_GLOBAL_SPEED = 23
  integer(c_int), parameter, public :: MRISPH_PARAM_SHIFTING_VELOCITY_CORRECTION = 24
  integer(c_int), parameter, public :: MRISPH_PARAM_FREE_SURFACE = 25
  integer(c_int), parameter, public :: MRISPH_PARAM_FREE_SURFACE_THRESHOLD = 26
  integer(c_int), parameter, public :: MRISPH_PARAM_DOMAIN_MARGIN = 27
  integer(c_int), parameter, public :: MRISPH_PARAM_DRY_WALL_HEIGHT = 28
  integer(c_int), parameter, public :: MRISPH_PARAM_WALL_GAP = 29
  integer(c_int), parameter, public :: MRISPH_PARAM_CLAMP_NEGATIVE_PRESSURE = 30
  integer(c_int), parameter, public :: MRISPH_PARAM_SLIP_WALLS = 31
  integer(c_int), parameter, public :: MRISPH_PARAM_SURFACE_FIRST_ORDER_RADIUS = 32
  integer(c_int), parameter, public :: MRISPH_PARAM_SURFACE_NEGATIVITY = 33
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_POSITION_FRACTION = 34
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_POSITION_FRACTION_OTHER = 35
  integer(c_int), parameter, public :: MRISPH_PARAM_HYPERVISCOSITY_VARIABLE = 36
  integer(c_int), parameter, public :: MRISPH_PARAM_HYPERVISCOSITY_FIXED = 37
  integer(c_int), parameter, public :: MRISPH_PARAM_GRAVITY_Z = 38
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_MULTIGRID_REUSE = 39
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_CARRIED_DIVERGENCE = 40
  integer(c_int), parameter, public :: MRISPH_PARAM_PPE_WARM_START_ORDER = 41
  integer(c_int), parameter, public :: MRISPH_SMOOTHING_MODE = 0
  integer(c_int), parameter, public :: MRISPH_SMOOTHING_LARGE = 1
  integer(c_int), parameter, public :: MRISPH_SMOOTHING_PAIR_MEAN = 2
  integer(c_int), parameter, public :: MRISPH_SOURCE_HIGH_ORDER = 0
  integer(c_int), parameter, public :: MRISPH_SOURCE_KERNEL_GRADIENT = 1
  integer(c_int), parameter, public :: MRISPH_PPE_BICGSTAB_JACOBI = 0
  integer(c_int), parameter, public :: MRISPH_PPE_SPARSE_LU = 1
  integer(c_int), parameter, public :: MRISPH_PPE_BICGSTAB_AMG = 2
  integer(c_int), parameter, public :: MRISPH_WEIGHT_PAPER = 0
  integer(c_int), parameter, public :: MRISPH_WEIGHT_OVER_R = 1
  integer(c_int), parameter, public :: MRISPH_FREE_SURFACE_AUTO = 0
  integer(c_int), parameter, public :: MRISPH_FREE_SURFACE_ON = 1
  integer(c_int), parameter, public :: MRISPH_FREE_SURFACE_OFF = 2
  integer(c_int), parameter, public :: MRISPH_FIELD_POSITION = 0
  integer(c_int), parameter, public :: MRISPH_FIELD_VELOCITY = 1
  integer(c_int), parameter, public :: MRISPH_FIELD_PRESSURE = 2
  integer(c_int), parameter, public :: MRISPH_FIELD_DENSITY = 3
  integer(c_int), parameter, public :: MRISPH_FIELD_SPACING = 4
  integer(c_int), parameter, public :: MRISPH_FIELD_SMOOTHING_LENGTH = 5
  integer(c_int), parameter, public :: MRISPH_FIELD_KIND = 6
  integer(c_int), parameter, public :: MRISPH_FIELD_FREE_SURFACE = 7
  integer(c_int), parameter, public :: MRISPH_LOG_ERROR = 0
  integer(c_int), parameter, public :: MRISPH_LOG_WARNING = 1
  integer(c_int), parameter, public :: MRISPH_LOG_INFO = 2
  integer(c_int), parameter, public :: MRISPH_STOP_REACHED_END = 0
  integer(c_int), parameter, public :: MRISPH_STOP_HOST = 1
  integer(c_int), parameter, public :: MRISPH_STOP_BLOWN_UP = 2
  integer(c_int), parameter, public :: MRISPH_STOP_MAX_STEPS = 3
  integer(c_int), parameter, public :: MRISPH_STOP_ERROR = 4
  integer(c_int), parameter, public :: MRISPH_COLOUR_MAP_DIVERGING = 0
  integer(c_int), parameter, public :: MRISPH_COLOUR_MAP_SEQUENTIAL = 1

  !> Statistics of a solver (MrisphStats); set size = c_sizeof(stats) before
  !> mrisph_solver_get_stats; unsigned 64-bit counts are read as c_int64_t.
  type, bind(c), public :: mrisph_stats
    integer(c_size_t) :: size
    integer(c_int64_t) :: steps
    integer(c_int64_t) :: failed_steps
    real(c_double) :: time_prediction
    real(c_double) :: time_ppe_build
    real(c_double) :: time_ppe_solve
    real(c_double) :: time_pressure_gradient
    real(c_double) :: time_correction
    real(c_double) :: time_shifting
    real(c_double) :: time_output
    integer(c_int64_t) :: last_ppe_iterations
    real(c_double) :: last_ppe_residual
    integer(c_int64_t) :: total_ppe_iterations
    real(c_double) :: max_ppe_residual
    integer(c_int64_t) :: last_ppe_nonzeros
    integer(c_int64_t) :: last_fallbacks
    integer(c_int64_t) :: total_fallbacks
    real(c_double) :: energy_prediction
    real(c_double) :: energy_projection
    real(c_double) :: energy_filter
    real(c_double) :: energy_shifting
  end type mrisph_stats

  !> Options of mrisph_solver_advance (MrisphAdvanceOptions): set size = c_sizeof(options),
  !> call mrisph_advance_options_default, then change fields; on_step is c_funloc of a
  !> bind(c) function (type(c_ptr), value :: solver, user_data) returning integer(c_int),
  !> or c_null_funptr; max_steps is unsigned in C.
  type, bind(c), public :: mrisph_advance_options
    integer(c_size_t) :: size
    real(c_double) :: cfl
    real(c_double) :: fixed_dt
    integer(c_int) :: max_retries
    real(c_double) :: retry_factor
    real(c_double) :: blow_up_fraction
    real(c_double) :: reference_dt
    integer(c_int64_t) :: max_steps
    type(c_funptr) :: on_step
    type(c_ptr) :: user_data
  end type mrisph_advance_options

  !> What mrisph_solver_advance did (MrisphAdvanceReport): set size = c_sizeof(report) first;
  !> stop is an MRISPH_STOP_* value; unsigned 64-bit counts are read as c_int64_t.
  type, bind(c), public :: mrisph_advance_report
    integer(c_size_t) :: size
    integer(c_int) :: stop
    integer(c_int) :: status
    integer(c_int64_t) :: steps
    integer(c_int64_t) :: retries
    real(c_double) :: time
    real(c_double) :: min_dt
    real(c_double) :: max_dt
    real(c_double) :: last_dt
    real(c_double) :: suggested_dt
    real(c_double) :: reference_dt
  end type mrisph_advance_report

  !> One panel of a PNG map (MrisphPanel): title (C string), n, then c_loc of the positions
  !> (2n), spacing (n) and values (n) arrays.
  type, bind(c), public :: mrisph_panel
    type(c_ptr) :: title
    integer(c_size_t) :: n
    type(c_ptr) :: positions
    type(c_ptr) :: spacing
    type(c_ptr) :: values
  end type mrisph_panel

  interface

    subroutine mrisph_version(major, minor, patch) bind(c, name='mrisph_version')
      import
      integer(c_int), intent(out) :: major
      integer(c_int), intent(out) :: minor
      integer(c_int), intent(out) :: patch
    end subroutine mrisph_version

    function mrisph_library_abi_version() bind(c, name='mrisph_library_abi_version')
      import
      integer(c_int) :: mrisph_library_abi_version
    end function mrisph_library_abi_version

    function mrisph_check_abi(header_abi_version) bind(c, name='mrisph_check_abi')
      import
      integer(c_int) :: mrisph_check_abi
      integer(c_int), value :: header_abi_version
    end function mrisph_check_abi

    function mrisph_last_error_message() bind(c, name='mrisph_last_error_message')
      import
      type(c_ptr) :: mrisph_last_error_message
    end function mrisph_last_error_message

    function mrisph_status_name(status) bind(c, name='mrisph_status_name')
      import
      type(c_ptr) :: mrisph_status_name
      integer(c_int), value :: status
    end function mrisph_status_name

    function mrisph_particles_create(out) bind(c, name='mrisph_particles_create')
      import
      integer(c_int) :: mrisph_particles_create
      type(c_ptr), intent(out) :: out
    end function mrisph_particles_create

    function mrisph_particles_create_dim(dim, out) bind(c, name='mrisph_particles_create_dim')
      import
      integer(c_int) :: mrisph_particles_create_dim
      integer(c_int), value :: dim
      type(c_ptr), intent(out) :: out
    end function mrisph_particles_create_dim

    function mrisph_particles_dim(p, dim) bind(c, name='mrisph_particles_dim')
      import
      integer(c_int) :: mrisph_particles_dim
      type(c_ptr), value :: p
      integer(c_int), intent(out) :: dim
    end function mrisph_particles_dim

    subroutine mrisph_particles_destroy(p) bind(c, name='mrisph_particles_destroy')
      import
      type(c_ptr), value :: p
    end subroutine mrisph_particles_destroy

    function mrisph_particles_add(p, n, positions, spacing) bind(c, name='mrisph_particles_add')
      import
      integer(c_int) :: mrisph_particles_add
      type(c_ptr), value :: p
      integer(c_size_t), value :: n
      real(c_double), intent(in) :: positions(*)
      real(c_double), intent(in) :: spacing(*)
    end function mrisph_particles_add

    function mrisph_particles_add_kind(p, kind, n, positions, spacing) bind(c, name='mrisph_particles_add_kind')
      import
      integer(c_int) :: mrisph_particles_add_kind
      type(c_ptr), value :: p
      integer(c_int), value :: kind
      integer(c_size_t), value :: n
      real(c_double), intent(in) :: positions(*)
      real(c_double), intent(in) :: spacing(*)
    end function mrisph_particles_add_kind

    function mrisph_particles_add_block(p, kind, x_min, y_min, x_max, y_max, d) bind(c, name='mrisph_particles_add_block')
      import
      integer(c_int) :: mrisph_particles_add_block
      type(c_ptr), value :: p
      integer(c_int), value :: kind
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
      real(c_double), value :: d
    end function mrisph_particles_add_block

    function mrisph_particles_add_block_3d(p, kind, x_min, y_min, z_min, x_max, y_max, z_max, d) &
        bind(c, name='mrisph_particles_add_block_3d')
      import
      integer(c_int) :: mrisph_particles_add_block_3d
      type(c_ptr), value :: p
      integer(c_int), value :: kind
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: z_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
      real(c_double), value :: z_max
      real(c_double), value :: d
    end function mrisph_particles_add_block_3d

    function mrisph_particles_add_tank_walls(p, x_min, y_min, x_max, y_max, d, layers) &
        bind(c, name='mrisph_particles_add_tank_walls')
      import
      integer(c_int) :: mrisph_particles_add_tank_walls
      type(c_ptr), value :: p
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
      real(c_double), value :: d
      integer(c_size_t), value :: layers
    end function mrisph_particles_add_tank_walls

    function mrisph_particles_add_tank_walls_3d(p, x_min, y_min, z_min, x_max, y_max, z_max, d, layers) &
        bind(c, name='mrisph_particles_add_tank_walls_3d')
      import
      integer(c_int) :: mrisph_particles_add_tank_walls_3d
      type(c_ptr), value :: p
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: z_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
      real(c_double), value :: z_max
      real(c_double), value :: d
      integer(c_size_t), value :: layers
    end function mrisph_particles_add_tank_walls_3d

    function mrisph_particles_set_periodic_axes(p, periodic_x, periodic_y, x_min, y_min, x_max, y_max) &
        bind(c, name='mrisph_particles_set_periodic_axes')
      import
      integer(c_int) :: mrisph_particles_set_periodic_axes
      type(c_ptr), value :: p
      integer(c_int), value :: periodic_x
      integer(c_int), value :: periodic_y
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
    end function mrisph_particles_set_periodic_axes

    function mrisph_particles_set_periodic_axes_3d(p, periodic_x, periodic_y, periodic_z, x_min, y_min, z_min, x_max, y_max, &
        z_max) bind(c, name='mrisph_particles_set_periodic_axes_3d')
      import
      integer(c_int) :: mrisph_particles_set_periodic_axes_3d
      type(c_ptr), value :: p
      integer(c_int), value :: periodic_x
      integer(c_int), value :: periodic_y
      integer(c_int), value :: periodic_z
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: z_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
      real(c_double), value :: z_max
    end function mrisph_particles_set_periodic_axes_3d

    function mrisph_particles_set_periodic(p, x_min, y_min, x_max, y_max) bind(c, name='mrisph_particles_set_periodic')
      import
      integer(c_int) :: mrisph_particles_set_periodic
      type(c_ptr), value :: p
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
    end function mrisph_particles_set_periodic

    function mrisph_particles_set_periodic_3d(p, x_min, y_min, z_min, x_max, y_max, z_max) &
        bind(c, name='mrisph_particles_set_periodic_3d')
      import
      integer(c_int) :: mrisph_particles_set_periodic_3d
      type(c_ptr), value :: p
      real(c_double), value :: x_min
      real(c_double), value :: y_min
      real(c_double), value :: z_min
      real(c_double), value :: x_max
      real(c_double), value :: y_max
      real(c_double), value :: z_max
    end function mrisph_particles_set_periodic_3d

    function mrisph_particles_len(p, n) bind(c, name='mrisph_particles_len')
      import
      integer(c_int) :: mrisph_particles_len
      type(c_ptr), value :: p
      integer(c_size_t), intent(out) :: n
    end function mrisph_particles_len

    function mrisph_particles_get_positions(p, out, len) bind(c, name='mrisph_particles_get_positions')
      import
      integer(c_int) :: mrisph_particles_get_positions
      type(c_ptr), value :: p
      real(c_double), intent(inout) :: out(*)
      integer(c_size_t), value :: len
    end function mrisph_particles_get_positions

    function mrisph_particles_get_spacing(p, out, len) bind(c, name='mrisph_particles_get_spacing')
      import
      integer(c_int) :: mrisph_particles_get_spacing
      type(c_ptr), value :: p
      real(c_double), intent(inout) :: out(*)
      integer(c_size_t), value :: len
    end function mrisph_particles_get_spacing

    function mrisph_particles_set_smoothing_ratio(p, k) bind(c, name='mrisph_particles_set_smoothing_ratio')
      import
      integer(c_int) :: mrisph_particles_set_smoothing_ratio
      type(c_ptr), value :: p
      real(c_double), value :: k
    end function mrisph_particles_set_smoothing_ratio

    function mrisph_particles_set_taylor_weight(p, weight) bind(c, name='mrisph_particles_set_taylor_weight')
      import
      integer(c_int) :: mrisph_particles_set_taylor_weight
      type(c_ptr), value :: p
      integer(c_int), value :: weight
    end function mrisph_particles_set_taylor_weight

    function mrisph_particles_set_max_condition(p, max_condition) bind(c, name='mrisph_particles_set_max_condition')
      import
      integer(c_int) :: mrisph_particles_set_max_condition
      type(c_ptr), value :: p
      real(c_double), value :: max_condition
    end function mrisph_particles_set_max_condition

    function mrisph_particles_set_threads(p, threads) bind(c, name='mrisph_particles_set_threads')
      import
      integer(c_int) :: mrisph_particles_set_threads
      type(c_ptr), value :: p
      integer(c_size_t), value :: threads
    end function mrisph_particles_set_threads

    function mrisph_gradient(p, mr_mode, operator_order, phi, n, out, out_len) bind(c, name='mrisph_gradient')
      import
      integer(c_int) :: mrisph_gradient
      type(c_ptr), value :: p
      integer(c_int), value :: mr_mode
      integer(c_int), value :: operator_order
      real(c_double), intent(in) :: phi(*)
      integer(c_size_t), value :: n
      real(c_double), intent(inout) :: out(*)
      integer(c_size_t), value :: out_len
    end function mrisph_gradient

    function mrisph_laplacian(p, mr_mode, operator_order, phi, n, out, out_len) bind(c, name='mrisph_laplacian')
      import
      integer(c_int) :: mrisph_laplacian
      type(c_ptr), value :: p
      integer(c_int), value :: mr_mode
      integer(c_int), value :: operator_order
      real(c_double), intent(in) :: phi(*)
      integer(c_size_t), value :: n
      real(c_double), intent(inout) :: out(*)
      integer(c_size_t), value :: out_len
    end function mrisph_laplacian

    function mrisph_hessian(p, mr_mode, operator_order, phi, n, out, out_len) bind(c, name='mrisph_hessian')
      import
      integer(c_int) :: mrisph_hessian
      type(c_ptr), value :: p
      integer(c_int), value :: mr_mode
      integer(c_int), value :: operator_order
      real(c_double), intent(in) :: phi(*)
      integer(c_size_t), value :: n
      real(c_double), intent(inout) :: out(*)
      integer(c_size_t), value :: out_len
    end function mrisph_hessian

    function mrisph_stencil_fallbacks(p, mr_mode, first_order, zeroth_order) bind(c, name='mrisph_stencil_fallbacks')
      import
      integer(c_int) :: mrisph_stencil_fallbacks
      type(c_ptr), value :: p
      integer(c_int), value :: mr_mode
      integer(c_size_t), intent(out) :: first_order
      integer(c_size_t), intent(out) :: zeroth_order
    end function mrisph_stencil_fallbacks

    function mrisph_solver_create(p, out) bind(c, name='mrisph_solver_create')
      import
      integer(c_int) :: mrisph_solver_create
      type(c_ptr), value :: p
      type(c_ptr), intent(out) :: out
    end function mrisph_solver_create

    subroutine mrisph_solver_destroy(s) bind(c, name='mrisph_solver_destroy')
      import
      type(c_ptr), value :: s
    end subroutine mrisph_solver_destroy

    function mrisph_solver_dim(s, dim) bind(c, name='mrisph_solver_dim')
      import
      integer(c_int) :: mrisph_solver_dim
      type(c_ptr), value :: s
      integer(c_int), intent(out) :: dim
    end function mrisph_solver_dim

    function mrisph_solver_set_mr_mode(s, mr_mode) bind(c, name='mrisph_solver_set_mr_mode')
      import
      integer(c_int) :: mrisph_solver_set_mr_mode
      type(c_ptr), value :: s
      integer(c_int), value :: mr_mode
    end function mrisph_solver_set_mr_mode

    function mrisph_solver_set_threads(s, threads) bind(c, name='mrisph_solver_set_threads')
      import
      integer(c_int) :: mrisph_solver_set_threads
      type(c_ptr), value :: s
      integer(c_size_t), value :: threads
    end function mrisph_solver_set_threads

    function mrisph_solver_set_parameter(s, parameter, value) bind(c, name='mrisph_solver_set_parameter')
      import
      integer(c_int) :: mrisph_solver_set_parameter
      type(c_ptr), value :: s
      integer(c_int), value :: parameter
      real(c_double), value :: value
    end function mrisph_solver_set_parameter

    function mrisph_solver_get_parameter(s, parameter, value) bind(c, name='mrisph_solver_get_parameter')
      import
      integer(c_int) :: mrisph_solver_get_parameter
      type(c_ptr), value :: s
      integer(c_int), value :: parameter
      real(c_double), intent(out) :: value
    end function mrisph_solver_get_parameter

    function mrisph_solver_set_int_parameter(s, parameter, value) bind(c, name='mrisph_solver_set_int_parameter')
      import
      integer(c_int) :: mrisph_solver_set_int_parameter
      type(c_ptr), value :: s
      integer(c_int), value :: parameter
      integer(c_int), value :: value
    end function mrisph_solver_set_int_parameter

    function mrisph_solver_get_int_parameter(s, parameter, value) bind(c, name='mrisph_solver_get_int_parameter')
      import
      integer(c_int) :: mrisph_solver_get_int_parameter
      type(c_ptr), value :: s
      integer(c_int), value :: parameter
      integer(c_int), intent(out) :: value
    end function mrisph_solver_get_int_parameter

    function mrisph_solver_field_len(s, field, len) bind(c, name='mrisph_solver_field_len')
      import
      integer(c_int) :: mrisph_solver_field_len
      type(c_ptr), value :: s
      integer(c_int), value :: field
      integer(c_size_t), intent(out) :: len
    end function mrisph_solver_field_len

    function mrisph_solver_get_field(s, field, out, len) bind(c, name='mrisph_solver_get_field')
      import
      integer(c_int) :: mrisph_solver_get_field
      type(c_ptr), value :: s
      integer(c_int), value :: field
      real(c_double), intent(inout) :: out(*)
      integer(c_size_t), value :: len
    end function mrisph_solver_get_field

    function mrisph_solver_set_field(s, field, values, len) bind(c, name='mrisph_solver_set_field')
      import
      integer(c_int) :: mrisph_solver_set_field
      type(c_ptr), value :: s
      integer(c_int), value :: field
      real(c_double), intent(in) :: values(*)
      integer(c_size_t), value :: len
    end function mrisph_solver_set_field

    function mrisph_solver_step(s, dt) bind(c, name='mrisph_solver_step')
      import
      integer(c_int) :: mrisph_solver_step
      type(c_ptr), value :: s
      real(c_double), value :: dt
    end function mrisph_solver_step

    function mrisph_solver_set_log_callback(s, callback, user_data, max_level) bind(c, name='mrisph_solver_set_log_callback')
      import
      integer(c_int) :: mrisph_solver_set_log_callback
      type(c_ptr), value :: s
      type(c_funptr), value :: callback
      type(c_ptr), value :: user_data
      integer(c_int), value :: max_level
    end function mrisph_solver_set_log_callback

    function mrisph_solver_suggest_dt(s, cfl, dt) bind(c, name='mrisph_solver_suggest_dt')
      import
      integer(c_int) :: mrisph_solver_suggest_dt
      type(c_ptr), value :: s
      real(c_double), value :: cfl
      real(c_double), intent(out) :: dt
    end function mrisph_solver_suggest_dt

    function mrisph_solver_time(s, t) bind(c, name='mrisph_solver_time')
      import
      integer(c_int) :: mrisph_solver_time
      type(c_ptr), value :: s
      real(c_double), intent(out) :: t
    end function mrisph_solver_time

    function mrisph_solver_get_stats(s, out) bind(c, name='mrisph_solver_get_stats')
      import
      integer(c_int) :: mrisph_solver_get_stats
      type(c_ptr), value :: s
      type(mrisph_stats), intent(inout) :: out
    end function mrisph_solver_get_stats

    function mrisph_advance_options_default(options) bind(c, name='mrisph_advance_options_default')
      import
      integer(c_int) :: mrisph_advance_options_default
      type(mrisph_advance_options), intent(inout) :: options
    end function mrisph_advance_options_default

    function mrisph_solver_advance(s, t_end, options, report) bind(c, name='mrisph_solver_advance')
      import
      integer(c_int) :: mrisph_solver_advance
      type(c_ptr), value :: s
      real(c_double), value :: t_end
      type(mrisph_advance_options), intent(in) :: options
      type(mrisph_advance_report), intent(inout) :: report
    end function mrisph_solver_advance

    function mrisph_solver_write_vtk(s, path) bind(c, name='mrisph_solver_write_vtk')
      import
      integer(c_int) :: mrisph_solver_write_vtk
      type(c_ptr), value :: s
      character(kind=c_char), intent(in) :: path(*)
    end function mrisph_solver_write_vtk

    function mrisph_vtk_series_create(pvd_path, out) bind(c, name='mrisph_vtk_series_create')
      import
      integer(c_int) :: mrisph_vtk_series_create
      character(kind=c_char), intent(in) :: pvd_path(*)
      type(c_ptr), intent(out) :: out
    end function mrisph_vtk_series_create

    function mrisph_vtk_series_write(series, s) bind(c, name='mrisph_vtk_series_write')
      import
      integer(c_int) :: mrisph_vtk_series_write
      type(c_ptr), value :: series
      type(c_ptr), value :: s
    end function mrisph_vtk_series_write

    function mrisph_vtk_series_len(series, count) bind(c, name='mrisph_vtk_series_len')
      import
      integer(c_int) :: mrisph_vtk_series_len
      type(c_ptr), value :: series
      integer(c_size_t), intent(out) :: count
    end function mrisph_vtk_series_len

    subroutine mrisph_vtk_series_destroy(series) bind(c, name='mrisph_vtk_series_destroy')
      import
      type(c_ptr), value :: series
    end subroutine mrisph_vtk_series_destroy

    function mrisph_write_png(path, n_panels, panels, colour_map, min, max, label, panel_px) bind(c, name='mrisph_write_png')
      import
      integer(c_int) :: mrisph_write_png
      character(kind=c_char), intent(in) :: path(*)
      integer(c_size_t), value :: n_panels
      type(mrisph_panel), intent(in) :: panels(*)
      integer(c_int), value :: colour_map
      real(c_double), value :: min
      real(c_double), value :: max
      character(kind=c_char), intent(in) :: label(*)
      integer(c_int32_t), value :: panel_px
    end function mrisph_write_png

    function mrisph_solver_save(s, path) bind(c, name='mrisph_solver_save')
      import
      integer(c_int) :: mrisph_solver_save
      type(c_ptr), value :: s
      character(kind=c_char), intent(in) :: path(*)
    end function mrisph_solver_save

    function mrisph_solver_load(path, out) bind(c, name='mrisph_solver_load')
      import
      integer(c_int) :: mrisph_solver_load
      character(kind=c_char), intent(in) :: path(*)
      type(c_ptr), intent(out) :: out
    end function mrisph_solver_load

    function mrisph_solver_load_dim(path, dim, out) bind(c, name='mrisph_solver_load_dim')
      import
      integer(c_int) :: mrisph_solver_load_dim
      character(kind=c_char), intent(in) :: path(*)
      integer(c_int), value :: dim
      type(c_ptr), intent(out) :: out
    end function mrisph_solver_load_dim

  end interface

  public :: mrisph_last_error

contains

  !> The calling thread's last failure in words, as a Fortran string.
  function mrisph_last_error() result(message)
    character(len=:), allocatable :: message
    ! Messages are short; the scan stops at the terminating NUL and reads nothing past it.
    integer, parameter :: longest = 65536
    type(c_ptr) :: p
    character(kind=c_char), pointer :: chars(:)
    integer :: i, n
    p = mrisph_last_error_message()
    call c_f_pointer(p, chars, [longest])
    n = 0
    do while (n < longest)
      if (chars(n + 1) == c_null_char) exit
      n = n + 1
    end do
    allocate(character(len=n) :: message)
    do i = 1, n
      message(i:i) = chars(i)
    end do
  end function mrisph_last_error

end module mrisph
