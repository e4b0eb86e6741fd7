"""Compile, or load from the cache, every kernel a solve or a published plan can reach.

``python -m climb_planner.precompile`` does it once, e.g. as a step of a
container image build (the cache then ships in the image; see ``_jit``). The
node calls ``precompile()`` before it says ``ready``, so no request ever waits
for the compiler.

Every kernel has one specialisation (its arguments are always arrays of the
same kinds, floats and ints; ``rk8_step`` has two, for its literal flag);
``precompile`` reaches all of them by running tiny solves down every path (every
scheme, the coarse-grid ladder, a warm start, a steep climb and an unreachable
target: the surveys of ``landscape``), the feasibility answers (``reach``) and
writing a tiny ~/path. With an empty cache a second process compiles the model,
then the steps' kernels, then the error estimate, the interpolation of the
guesses and the marches and searches of ``landscape``, while this one compiles
the sweep's forward step, the straight-line guess and the ~/path poses' kernels,
then Euler's passes (the model cached), the other passes (the steps cached), the
back-substitution and Newton, then runs the solves (the rest cached): each loads
the other's work from the cache, no kernel is compiled twice, and the two take
about as long. When the cache is complete (a marker file) it only loads. The
helper runs in a session of its own (a terminal's Ctrl-C reaches the node only)
and ends when this process does, however it ends; ``stop_helper`` ends it at
once.
"""

import os
import subprocess
import sys
import time

import numpy as np

from ._jit import CACHE_DIRECTORY, numba, PACKAGE_DIRECTORY
from .numerics import accuracy, landscape, newton, reach, schemes
from .numerics.guess import resample, straight_line_guess
from .numerics.inputs import Problem
from .numerics.model import PAPER_AIRCRAFT, rhs_and_jacobian
from .numerics.schemes import EULER, prolong_rk8, RK4, RK8, rk8_step, SCHEMES, STEP_SCRATCH
from .numerics.solver import solve_climb
from .numerics.sweep import back_substitute, forward_step
from .ros import cdr, poses

#: Written in the cache folder once every kernel is in it.
COMPLETE_MARKER = 'complete'
#: Printed by the helper process when the model's kernels, the steps', then the
#: rest, are in the cache.
_MODEL_DONE = 'model compiled'
_STEPS_DONE = 'steps compiled'
_LANDSCAPE_DONE = 'landscape compiled'
#: Whether this process has run ``precompile`` to the end.
_done = False


def _compile_forward_step():
    """Compile the sweep's forward step (the passes call it)."""
    coefficients = np.zeros((2, 4))
    forward_step(0, np.zeros((4, 4)), np.zeros(4), 0.0, 0.0, 0.0, coefficients, coefficients)


def _compile_back_substitution():
    """Compile the sweep's back-substitution (Newton calls it)."""
    coefficients = np.zeros((2, 4))
    back_substitute(coefficients, coefficients, 0.0, 0.0, 0.0, 0.0, np.zeros((4, 2)),
                    np.empty(4))


def _compile_model():
    """Compile the model and the small kernels Euler's step calls.

    That is all Euler's passes need besides the sweep's forward step.
    """
    u_n, increment = np.zeros(4), (0.0, 0.0, 0.0, 0.0)
    rhs_and_jacobian(0.0, 0.0, 1.0, PAPER_AIRCRAFT.kernel_constants())
    schemes._finish(u_n, increment, np.zeros((4, 4)), np.empty(4))
    schemes._scaled(1.0, increment)


def _compile_steps():
    """Compile ``rk8_step`` and the small kernels of ``rk4_step`` (after ``_compile_model``).

    ``rk8_step`` for either literal ``linearise`` flag (the specialisations its
    callers compile); ``euler_step`` and ``rk4_step`` are inlined into theirs.
    """
    vector, matrix, scratch = (numba.typeof(np.empty(shape)) for shape in ((4,), (4, 4),
                                                                           STEP_SCRATCH))
    for linearise in (True, False):
        rk8_step.compile((vector, numba.float64, vector, vector, matrix, vector,
                          numba.types.literal(linearise), scratch))
    zeros = (0.0, 0.0, 0.0)
    schemes._chain((zeros,) * 4, (zeros,) * 4, 1.0)


def _pass_arguments():
    """Return the arguments of a pass (``newton``) after its scheme: 4 steps of a straight line."""
    coefficients = np.empty((5, 4))
    return (straight_line_guess(35000.0, 960.0, 40.0, 0.0, 0.0, 4), 10.0,
            PAPER_AIRCRAFT.kernel_constants(), 0.0, 960.0, 0.0, coefficients, coefficients,
            np.empty(4), np.empty(4))


def _compile_euler_passes():
    """Compile Euler's two passes: they need the model's kernels only, not the other steps'."""
    for passes in (newton.LINEARISING_PASSES, newton.RESIDUAL_PASSES):
        passes[EULER](*_pass_arguments())


def _compile_passes():
    """Compile Newton's two passes, linearising and residual-only, of the other schemes."""
    for code in (RK4, RK8):
        for passes in (newton.LINEARISING_PASSES, newton.RESIDUAL_PASSES):
            passes[code](*_pass_arguments())


def _compile_newton():
    """Compile Newton's kernel on a straight-line guess: it needs the passes and the sweep only."""
    problem = Problem(target=35000.0, speed=960.0, horizon=40.0, altitude=0.0, x0=0.0,
                      scheme=SCHEMES['euler'], constants=PAPER_AIRCRAFT.kernel_constants(),
                      tolerance=1e-10, residual_tolerance=1e-10, max_iterations=2)
    newton.run_newton(problem, straight_line_guess(35000.0, 960.0, 40.0, 0.0, 0.0, 4),
                      np.zeros(1))


def _solve_reachable():
    """Run tiny solves down every path of a reachable target: ladder, Newton, warm start, steep."""
    for scheme in SCHEMES:
        first = solve_climb(35000.0, 960.0, 40.0, nodes=800, scheme=scheme)
        solve_climb(35000.0, 960.0, 40.0, nodes=800, scheme=scheme, initial_guess=first)
        solve_climb(35000.0, 960.0, 40.0, nodes=800, scheme=scheme, climb='steep')


def _solve_unreachable():
    """Run a tiny solve of an unreachable target (the reachability search), every scheme."""
    for scheme in SCHEMES:
        solve_climb(60000.0, 960.0, 40.0, nodes=16, scheme=scheme)


def _build_path():
    """Write a tiny ~/path (``poses`` and ``cdr``: what every published plan takes)."""
    samples = np.linspace(0.0, 1.0, 3)
    cdr.path((0, 0), 'map', *poses.path_poses(samples, samples, samples, samples, (0, 0), 2))


def _compile_landscape():
    """Compile the marches and the searches of ``landscape`` (every scheme's surveys).

    And ``prolong_rk8``, ``rk8``'s guess: a march too.
    """
    constants = PAPER_AIRCRAFT.kernel_constants()
    prolong_rk8(np.zeros((4, 2)), np.empty((4, 5)), 10.0, constants)
    landscape.march_path(EULER, constants, 1.0, 0.0, 960.0, 0.0, 40.0, 4)
    landscape.survey(RK8, constants, 0.0, 960.0, 0.0, 40.0, 2, 35000.0)
    landscape.roots_in(RK8, constants, 0.0, 960.0, 0.0, 40.0, 2, 35000.0, 1.0, 1.3, True, 1.1)
    landscape.local_folds(RK8, constants, 1.3, True, 0.0, 960.0, 0.0, 40.0, 2)


def _answer_reach():
    """Run the feasibility answers: a band, a shortest horizon, a tiny envelope."""
    reach.reachable_band(960.0, 40.0)
    reach.shortest_horizon(20000.0, 960.0)
    reach.envelope([500.0, 900.0], [20.0, 40.0], altitudes=[20000.0])


def _compile_estimate():
    """Compile the error estimate and the interpolation of the guesses, every scheme's points.

    On a plan of ones: the straight-line guess's kernel is the node process's to
    compile, and this runs in the helper. ``rk8``'s guess, ``prolong_rk8``, is a
    march: see ``_compile_landscape``.
    """
    u = np.ones((4, 9))
    accuracy.error_estimate(u, (4, np.ascontiguousarray(u[:, ::2])), SCHEMES['euler'], 0.0)
    for points in sorted({scheme.guess_points for scheme in SCHEMES.values()}):
        resample(u, 4, points)
        resample((u[0], u[1], u[2], u[3]), 4, points)           # a warm start's rows


def _helper():
    """Body of the helper process (module docstring)."""
    _compile_model()
    print(_MODEL_DONE, flush=True)
    _compile_steps()
    print(_STEPS_DONE, flush=True)
    _compile_estimate()
    _compile_landscape()
    print(_LANDSCAPE_DONE, flush=True)


#: The helper process while one runs (``stop_helper`` ends it).
_running_helper = None

#: The helper's code: it ends when this process does (its stdin, a pipe from
#: this process, then reads end-of-file), however this one ends.
_HELPER_CODE = """
import os, signal, sys, threading
signal.signal(signal.SIGINT, signal.SIG_DFL)
def orphaned():
    while os.read(0, 512):
        pass
    os._exit(0)
threading.Thread(target=orphaned, daemon=True).start()
sys.path.insert(0, {path!r})
from climb_planner.precompile import _helper
_helper()
"""


def _start_helper():
    """Start the helper process (this very package, whatever the working directory).

    In a session of its own: a terminal's Ctrl-C or a signal to this node's
    process group reaches this process only, which then ends the helper.
    """
    global _running_helper
    try:
        _running_helper = subprocess.Popen(
            [sys.executable, '-c', _HELPER_CODE.format(path=str(PACKAGE_DIRECTORY.parent))],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, start_new_session=True)
    except OSError:
        _running_helper = None
    return _running_helper


def stop_helper():
    """End the helper process, if one runs (safe from any thread, at any moment)."""
    helper = _running_helper
    if helper is not None and helper.poll() is None:
        helper.kill()
        helper.wait()


def _write_marker(marker):
    """Write the cache-complete marker in one step: a stop mid-write leaves none at all."""
    partial = f'{marker}.{os.getpid()}.tmp'
    with open(partial, 'w') as stream:
        stream.write('every kernel of this key is cached\n')
    os.replace(partial, marker)


def precompile():
    """Make every kernel ready in this process; return the seconds it took.

    Without numba (or with ``NUMBA_DISABLE_JIT=1``) there is nothing to compile;
    a second call has nothing left to do either.
    """
    global _done
    started = time.perf_counter()
    if _done or numba is None or numba.config.DISABLE_JIT:
        return 0.0
    marker = None if CACHE_DIRECTORY is None else os.path.join(CACHE_DIRECTORY,
                                                               COMPLETE_MARKER)
    helper = None
    if marker is not None and not os.path.exists(marker) and (os.cpu_count() or 1) > 1:
        helper = _start_helper()
    try:
        _compile_forward_step()
        _pass_arguments()               # compiles the straight-line guess
        _build_path()                   # while the helper starts
        if helper is not None:
            helper.stdout.readline()    # the model is cached (or the helper died)
        _compile_euler_passes()         # loads the model
        if helper is not None:
            helper.stdout.readline()    # the steps are cached (or the helper died)
        _compile_passes()               # loads the steps
        _compile_back_substitution()
        _compile_newton()
        if helper is not None:
            helper.stdout.readline()    # the rest is cached (or the helper died)
        _compile_estimate()             # loads it
        _solve_reachable()
        _solve_unreachable()
        _answer_reach()
    finally:
        stop_helper()
    if marker is not None:
        _write_marker(marker)
    _done = True
    return time.perf_counter() - started


def main():
    """Entry point of ``python -m climb_planner.precompile``."""
    seconds = precompile()
    print(f'climb_planner kernels ready in {seconds:.2f} s; cache: {CACHE_DIRECTORY}')


if __name__ == '__main__':
    main()
