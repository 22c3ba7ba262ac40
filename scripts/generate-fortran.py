#!/usr/bin/env python3
"""Regenerates include/mrisph.f90 (Fortran iso_c_binding interfaces) from include/mrisph.h.

Run after the C header changes: python3 scripts/generate-fortran.py (scripts/regenerate.sh runs
it). With --output FILE it writes there instead; the test suite regenerates the module into a
temporary file and fails unless it is byte for byte the committed one, so the interfaces'
argument lists, types and `value` attributes always match the header."""
import os
import re
import sys

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
h = open(os.path.join(root, 'include', 'mrisph.h')).read()
defines=re.findall(r'^#define (MRISPH_\w+) (-?\d+)$',h,re.M)
decls=re.findall(r'^((?:int|void|const char \*)\s*\*?\s*mrisph_\w+\([^;]*\));',h,re.M|re.S)
out=[]
W=out.append
W("""! mrisph: Fortran 2003 bindings (iso_c_binding) for the C ABI in mrisph.h.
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
""")
for name,val in defines:
    W(f"  integer(c_int), parameter, public :: {name} = {val}")
W("")
# The structs of the header, field by field (unsigned 64-bit counts are read as c_int64_t;
# pointers as c_ptr, to be set with c_loc).
struct_notes = {
    'MrisphStats': 'Statistics of a solver (MrisphStats); set size = c_sizeof(stats) before\n  !> mrisph_solver_get_stats; unsigned 64-bit counts are read as c_int64_t.',
    'MrisphAdvanceOptions': 'Options of mrisph_solver_advance (MrisphAdvanceOptions): set size = c_sizeof(options),\n  !> call mrisph_advance_options_default, then change fields; on_step is c_funloc of a\n  !> bind(c) function (type(c_ptr), value :: solver, user_data) returning integer(c_int),\n  !> or c_null_funptr; max_steps is unsigned in C.',
    'MrisphAdvanceReport': 'What mrisph_solver_advance did (MrisphAdvanceReport): set size = c_sizeof(report) first;\n  !> stop is an MRISPH_STOP_* value; unsigned 64-bit counts are read as c_int64_t.',
    'MrisphPanel': 'One panel of a PNG map (MrisphPanel): title (C string), n, then c_loc of the positions\n  !> (2n), spacing (n) and values (n) arrays.',
}
field_types = {
    'uint64_t': 'integer(c_int64_t)', 'double': 'real(c_double)', 'size_t': 'integer(c_size_t)',
    'int': 'integer(c_int)', 'const char *': 'type(c_ptr)', 'const double *': 'type(c_ptr)',
    'void *': 'type(c_ptr)', 'MrisphStepCallback': 'type(c_funptr)',
}
for name, body in re.findall(r'^typedef struct (Mrisph\w+) \{\n(.*?)^\} \1;', h, re.M | re.S):
    fname = 'mrisph_' + re.sub(r'(?<!^)(?=[A-Z])', '_', name[len('Mrisph'):]).lower()
    W(f"  !> {struct_notes.get(name, name)}")
    W(f"  type, bind(c), public :: {fname}")
    # Every declaration line of the body must be a field this script maps (a line it does not
    # recognise would silently go missing from the Fortran type and shift the others).
    lines = [l for l in body.split('\n') if l.strip().endswith(';')]
    fields = re.findall(r'^  ([A-Za-z_0-9 ]+?\s*\*?)\s*(\w+);$', body, re.M)
    if len(fields) != len(lines):
        raise Exception(f"unparsed field declarations in {name}: {lines}")
    for ctype, field in fields:
        ctype = ctype.strip()
        if ctype not in field_types:
            raise Exception(f"unmapped field type {ctype!r} of {name}.{field}")
        W(f"    {field_types[ctype]} :: {field}")
    W(f"  end type {fname}")
    W("")
W("  interface")
W("")
def ftype(ctype,name):
    c=ctype.strip()
    arrays={'phi','out','positions','spacing','values'}
    if re.match(r'(const )?struct Mrisph(Particles|Solver|VtkSeries) \*\*$',c): return "type(c_ptr), intent(out) :: "+name
    if re.match(r'(const )?struct Mrisph(Particles|Solver|VtkSeries) \*$',c): return "type(c_ptr), value :: "+name
    # intent(inout): the caller sets the struct's size member before the call.
    if c=='struct MrisphStats *': return "type(mrisph_stats), intent(inout) :: "+name
    if c=='const struct MrisphPanel *': return "type(mrisph_panel), intent(in) :: "+name+"(*)"
    if c=='const struct MrisphAdvanceOptions *': return "type(mrisph_advance_options), intent(in) :: "+name
    if c=='struct MrisphAdvanceOptions *': return "type(mrisph_advance_options), intent(inout) :: "+name
    if c=='struct MrisphAdvanceReport *': return "type(mrisph_advance_report), intent(inout) :: "+name
    if c=='MrisphLogCallback': return "type(c_funptr), value :: "+name
    if c=='void *': return "type(c_ptr), value :: "+name
    if c=='int': return "integer(c_int), value :: "+name
    if c=='double': return "real(c_double), value :: "+name
    if c=='size_t': return "integer(c_size_t), value :: "+name
    if c=='uint32_t': return "integer(c_int32_t), value :: "+name
    if c=='const char *': return "character(kind=c_char), intent(in) :: "+name+"(*)"
    if c=='const double *': return "real(c_double), intent(in) :: "+name+"(*)"
    if c=='double *' and name in arrays: return "real(c_double), intent(inout) :: "+name+"(*)"
    if c=='double *': return "real(c_double), intent(out) :: "+name
    if c=='int *': return "integer(c_int), intent(out) :: "+name
    if c=='size_t *': return "integer(c_size_t), intent(out) :: "+name
    raise Exception(f"unmapped {c!r} {name}")
names=[]
for d in decls:
    d=re.sub(r'\s+',' ',d)
    m=re.match(r'(int|void|const char \*)\s*\*?\s*(mrisph_\w+)\((.*)\)$',d)
    ret,fname,args=m.groups()
    if d.startswith('const char *'): ret='const char *'
    names.append(fname)
    params=[] if args.strip()=='void' else [a.strip() for a in args.split(',')]
    pn=[];pt=[]
    for a in params:
        mm=re.match(r'(.*?)(\w+)$',a)
        t,n=mm.groups(); pn.append(n); pt.append(ftype(t,n))
    kind='subroutine' if ret=='void' else 'function'
    header = f"    {kind} {fname}({', '.join(pn)}) bind(c, name='{fname}')"
    first = f"    {kind} {fname}({', '.join(pn)}) &"
    if len(header) <= 132:
        W(header)
    elif len(first) <= 132:
        # Free-form Fortran lines end at column 132: continue the binding on the next line.
        W(first)
        W(f"        bind(c, name='{fname}')")
    else:
        # The argument list alone is too long: continue it on as many lines as it needs.
        line = f"    {kind} {fname}("
        for k, a in enumerate(pn):
            piece = a + (", " if k + 1 < len(pn) else ") &")
            if len((line + piece).rstrip()) + (0 if k + 1 == len(pn) else 2) > 132:
                W(line.rstrip() + " &")
                line = "        "
            line += piece
        last = line[:-len(" &")] + f" bind(c, name='{fname}')"
        if len(last) <= 132:
            W(last)
        else:
            W(line)
            W(f"        bind(c, name='{fname}')")
    W("      import")
    if ret=='int': W(f"      integer(c_int) :: {fname}")
    if ret=='const char *': W(f"      type(c_ptr) :: {fname}")
    for t in pt: W("      "+t)
    W(f"    end {kind} {fname}")
    W("")
W("""  end interface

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

end module mrisph""")
# Free-form Fortran ends a line at column 132 (gfortran -Werror refuses a longer one).
long_lines = [l for l in "\n".join(out).split("\n") if len(l) > 132]
if long_lines:
    raise Exception(f"lines longer than 132 columns: {long_lines}")
target = os.path.join(root, 'include', 'mrisph.f90')
if len(sys.argv) == 3 and sys.argv[1] == '--output':
    target = sys.argv[2]
open(target, 'w').write("\n".join(out)+"\n")
print(len(names), "functions,", len(defines), "constants")
