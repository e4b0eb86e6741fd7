"""Kernels: compiled before the node is ready, cached outside the package, never stale."""

import json
import os
import pathlib
import shutil
import stat
import subprocess
import sys
import threading

from climb_planner import _jit, PAPER_AIRCRAFT, precompile
from climb_planner.numerics.schemes import EULER
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
needs_numba = pytest.mark.skipif(_jit.numba is None or _jit.numba.config.DISABLE_JIT,
                                 reason='the kernels run as plain Python')

#: After precompile(): every request a user can make, and the kernels' signatures.
NO_COMPILE_AFTER_PRECOMPILE = """
import dataclasses, json
import numpy as np
from climb_planner import precompile
from climb_planner import envelope, PAPER_AIRCRAFT, reachable_band, shortest_horizon, solve_climb
from climb_planner.numerics import accuracy, guess, model, newton, passes, resolve, schemes
from climb_planner.numerics import shooting
from climb_planner.numerics import sweep
from climb_planner.ros import cdr, poses

def signatures():
    return {f'{m.__name__}.{n}': len(k.signatures)
            for m in (accuracy, guess, model, newton, passes, poses, resolve, schemes,
                      shooting, sweep)
            for n, k in vars(m).items() if hasattr(k, 'signatures') and hasattr(k, 'py_func')}

precompile.precompile()
before = signatures()
heavy = dataclasses.replace(PAPER_AIRCRAFT, mass=300000.0, wing_area=3000.0)
for scheme in ('euler', 'rk4', 'rk8'):
    last = None
    for nodes in (2, 3, 7, 99, 100, 801, 6400, 20001):
        last = solve_climb(35000.0, 960.0, 40.0, nodes=nodes, scheme=scheme) or last
        solve_climb(34000.0, 950.0, 41.0, nodes=nodes + 1, scheme=scheme, initial_guess=last)
    solve_climb(40000.0, 960.0, 40.0, nodes=500, scheme=scheme)              # unreachable
    solve_climb(np.float32(30000.0), np.float64(900.0), np.int64(40), nodes=np.int64(300),
                scheme=scheme, aircraft=heavy, initial_altitude=1000, initial_x=-5.0)
    solve_climb(0.0, 900.0, 60.0, initial_altitude=30000.0, scheme=scheme)  # descent
    solve_climb(35000.0, 960.0, 40.0, nodes=500, max_iterations=1, scheme=scheme)
    solve_climb(35000.0, 960.0, 40.0, nodes=500, tolerance=1e-3, residual_tolerance=1e-4,
                scheme=scheme)
    solve_climb(37630.0, 960.0, 40.0, scheme=scheme)                          # near the bound
    solve_climb(35000.0, 960.0, 40.0, accuracy=1e-5, scheme=scheme)          # chosen steps
    solve_climb(5647.4, 1300.0, 600.0, nodes=2000, scheme=scheme)           # ladder restart
    solve_climb(35000.0, 960.0, 40.0, nodes=500, scheme=scheme, climb='steep')  # shooting
    solve_climb(7390.0, 818.0, 177.0, initial_altitude=12068.0, scheme=scheme, climb='steep')
# The feasibility answers: a band, shortest horizons (a climb, a descent), maps.
reachable_band(960.0, 40.0, initial_altitude=1000.0, aircraft=heavy)
shortest_horizon(35000.0, 960.0)
shortest_horizon(2000.0, 800.0, initial_altitude=20000.0, accuracy=1e-9)
envelope(np.linspace(400.0, 1300.0, 30), np.linspace(10.0, 120.0, 30), altitudes=[20000.0])
# ~/path as the node writes it: decimated and full, frame_ids of every alignment, any stamp.
plan = solve_climb(35000.0, 960.0, 40.0, nodes=1000)
for max_poses in (2, 500, 1001, 1000001):
    for frame_id in ('m', 'map', 'base_link', 'a_rather_long_frame_name'):
        cdr.path((2 ** 31 - 1, 999999999), frame_id, *poses.path_poses(
            plan.t, plan.h, plan.gamma, plan.x, (np.int64(7), 0), max_poses))
print(json.dumps({'before': before, 'after': signatures()}))
"""


@needs_numba
def test_every_request_finds_its_kernels_compiled():
    done = subprocess.run([sys.executable, '-c', NO_COMPILE_AFTER_PRECOMPILE],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result['after'] == result['before']
    compiled = {name for name, count in result['before'].items() if count}
    assert {'climb_planner.' + name for name in (
        'numerics.newton._newton', 'numerics.passes._linearise_rk8',
        'numerics.passes._residual_rk8', 'numerics.shooting._run',
        'numerics.schemes.prolong_rk8',
        'numerics.sweep.back_substitute', 'ros.poses._fill_poses')} <= compiled
    # At most the table's specialisations per kernel (0: inlined into its callers, or loaded
    # from the cache); rk8_step's are one per literal linearise flag its callers pass.
    allowed = specialisations()
    assert all(count <= allowed.get(name.rsplit('.', 1)[1], 1)
               for name, count in result['before'].items()), result['before']


def specialisations():
    """Return {kernel's name: its signatures in ``precompile.KERNELS``} (the names are unique).

    By its table name and by its Python function's (``sweep.forward_step`` is
    ``_forward_step``'s).
    """
    counts = {}
    for entry, kernel in zip(precompile.KERNELS, precompile.dispatchers().values()):
        counts[entry[1]] = counts[kernel.py_func.__qualname__] = len(entry[2])
    return counts


#: A sitecustomize that records the kernels numba compiles in each process it starts in
#: (precompile's helper process included), as a JSON list in $COMPILE_RECORD/<pid>.json.
RECORD_COMPILES = """
import atexit, json, os
from numba.core import event

compiled = []


class Record(event.Listener):
    def on_start(self, ev):
        dispatcher = ev.data.get('dispatcher')
        if dispatcher is not None:
            function = dispatcher.py_func
            compiled.append(f'{function.__module__}.{function.__qualname__}')

    def on_end(self, ev):
        pass


event.register('numba:compile', Record())
path = os.path.join(os.environ['COMPILE_RECORD'], f'{os.getpid()}.json')
atexit.register(lambda: open(path, 'w').write(json.dumps(compiled)))
"""


@needs_numba
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason='one core: no helper process')
def test_a_cold_start_compiles_no_kernel_twice(tmp_path):
    """With an empty cache, precompile and its helper each compile a part, loading the other's.

    Between them they compile the table's kernels, each once (``rk8_step``: once
    for each literal flag), and no other; precompile says so first.
    """
    site = tmp_path / 'site'
    site.mkdir()
    (site / 'sitecustomize.py').write_text(RECORD_COMPILES)
    record = tmp_path / 'record'
    record.mkdir()
    path = os.pathsep.join(filter(None, [str(site), os.environ.get('PYTHONPATH')]))
    done = subprocess.run([sys.executable, '-m', 'climb_planner.precompile'],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, 'PYTHONPATH': path, 'COMPILE_RECORD': str(record),
                               'NUMBA_CACHE_DIR': str(tmp_path / 'cache')})
    assert done.returncode == 0, done.stderr
    processes = [[name for name in json.loads(file.read_text())
                  if name.startswith('climb_planner.')] for file in record.glob('*.json')]
    assert len(processes) == 2 and all(processes), processes    # the node's and the helper's
    first, second = (set(names) for names in processes)
    assert not first & second
    # Exactly the table's kernels (named by their Python functions), no other.
    table = {f'{kernel.py_func.__module__}.{kernel.py_func.__qualname__}'
             for kernel in precompile.dispatchers().values()}
    assert first | second == table
    assert f'compiling {len(precompile.KERNELS)} kernels into {tmp_path / "cache"}' in done.stdout
    allowed = specialisations()
    for names in processes:     # once each (rk8_step: once for each literal flag)
        assert all(names.count(name) <= allowed.get(name.rsplit('.', 1)[1], 1)
                   for name in names), names


@needs_numba
def test_every_kernel_releases_the_gil():
    from climb_planner.numerics import accuracy, guess, model, newton, passes, resolve
    from climb_planner.numerics import schemes, shooting, sweep
    from climb_planner.ros import poses
    kernels = [k for m in (accuracy, guess, model, newton, passes, poses, resolve, schemes,
                           shooting, sweep)
               for k in vars(m).values()
               if hasattr(k, 'targetoptions')]
    assert {id(k) for k in precompile.dispatchers().values()} <= {id(k) for k in kernels}
    assert all(k.targetoptions.get('nogil') for k in kernels)


def _seen_half_written(kernels, args, wanted, most):
    """Call each of ``kernels`` in turn, again and again; count calls seen half-written.

    Each call gets a fresh forward-coefficient array m (NaN until written;
    the pass writes its rows in order, the last at its last step). Another
    Python thread looks at m all the while: row 1 written but row N not yet is
    a moment inside the call, which Python code sees only if the kernel let go
    of the GIL. Returns, per kernel, how many of its calls were seen so, after
    rounds of calls until the first kernel's reach ``wanted`` or ``most`` rounds.
    """
    current, seen, done = [None], [set() for _ in kernels], [False]

    def look():
        while not done[0]:
            call = current[0]
            if call is not None:
                index, which, m = call
                if m[1, 1] == m[1, 1] and m[-1, 1] != m[-1, 1]:    # not NaN, NaN
                    seen[which].add(index)
    watcher = threading.Thread(target=look)
    watcher.start()
    try:
        for index in range(most):
            for which, kernel in enumerate(kernels):
                m = np.full((args[0].shape[1], 4), np.nan)
                current[0] = (index, which, m)
                kernel(*args[:6], m, *args[7:])
                current[0] = None
                assert np.isfinite(m[-1, 1])             # the pass ran to its last step
            if len(seen[0]) >= wanted:
                break
    finally:
        done[0] = True
        watcher.join()
    return [len(calls) for calls in seen]


@needs_numba
def test_a_long_kernel_lets_other_python_threads_run():
    """While a 10^6-step plan's linearising pass runs, another Python thread runs.

    The control is the same kernel compiled with ``nogil=False``, called in
    turn with it: during the control no Python code runs anywhere, so its
    half-written arrays are never seen, however the machine is loaded.
    """
    import numba
    from climb_planner.numerics import passes
    from climb_planner.numerics.guess import straight_line_guess
    nodes = 1_000_000
    args = (straight_line_guess(35000.0, 960.0, 40.0, 0.0, 0.0, nodes), 40.0 / nodes,
            PAPER_AIRCRAFT.kernel_constants(), 0.0, 960.0, 0.0, None,
            np.empty((nodes + 1, 4)), np.empty(4), np.empty(4))
    ours = passes.LINEARISING_PASSES[EULER]
    holding = numba.njit(nogil=False, error_model='numpy')(ours.py_func)
    released, held = _seen_half_written((ours, holding), args, wanted=3, most=200)
    assert released >= 3 and held == 0, (released, held)


def copy_package(target):
    """Copy the package sources (no caches) to ``target``/climb_planner; return that."""
    destination = target / 'climb_planner'
    shutil.copytree(ROOT / 'climb_planner', destination,
                    ignore=shutil.ignore_patterns('__pycache__', '_kernels'))
    return destination


def probe(package_parent, code, **env):
    """Run ``code`` with ``package_parent`` first on sys.path; return its stdout."""
    done = subprocess.run(
        [sys.executable, '-c', f'import sys; sys.path.insert(0, {str(package_parent)!r}); '
         + code], capture_output=True, text=True, timeout=600, cwd=package_parent,
        env={**os.environ, **env})
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


KEY = 'from climb_planner import _jit; print(_jit.cache_key(), _jit.CACHE_DIRECTORY)'


def test_key_follows_every_source_file(tmp_path):
    """Editing any module (an inlined callee in another file too) selects a new folder."""
    package = copy_package(tmp_path)
    key, folder = probe(tmp_path, KEY).split()
    assert key in folder and not folder.startswith(str(package))
    for name in ('numerics/model.py', 'numerics/schemes.py', 'numerics/sweep.py', 'ros/poses.py'):
        assert (package / name).is_file(), name         # an edit, not a new file
        with open(package / name, 'a') as stream:
            stream.write('\n# edited\n')
        edited, _ = probe(tmp_path, KEY).split()
        assert edited != key, name
        key = edited


def test_numba_cache_dir_wins_and_the_package_stays_clean(tmp_path):
    package = copy_package(tmp_path / 'install')
    chosen = tmp_path / 'chosen'
    _, folder = probe(package.parent, KEY, NUMBA_CACHE_DIR=str(chosen)).split()
    assert folder.startswith(str(chosen / 'climb_planner'))


@needs_numba
def test_read_only_install_location_works_and_gets_no_cache(tmp_path):
    """A solve from a read-only copy of the package: cached elsewhere, nothing written there."""
    package = copy_package(tmp_path / 'install')
    cache = tmp_path / 'cache'
    for path in [package, *package.rglob('*')]:
        path.chmod(path.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    try:
        out = probe(package.parent, 'import sys; sys.dont_write_bytecode = True; '
                    'from climb_planner import solve_climb, _jit; '
                    's = solve_climb(35000.0, 960.0, 40.0, nodes=300); '
                    'print(s.converged, _jit.CACHE_DIRECTORY)',
                    XDG_CACHE_HOME=str(cache), NUMBA_CACHE_DIR='')
    finally:
        for path in [package, *package.rglob('*')]:
            path.chmod(path.stat().st_mode | stat.S_IWUSR)
    converged, folder = out.split()
    assert converged == 'True' and folder.startswith(str(cache))
    assert list(cache.rglob('*.nbi'))
    assert not (package / '__pycache__').exists()


def test_the_table_lists_callees_before_their_callers():
    """``KERNELS``'s order is one the compile can follow: a kernel's callees come first."""
    table = precompile.dispatchers()
    order = list(table)
    assert len(order) == len(set(order)) == len(precompile.KERNELS)
    for position, name in enumerate(order):
        assert precompile.callees(table[name], table) <= set(order[:position]), name
    assert precompile.callees(table['numerics.schemes.prolong_rk8'], table) == {
        'numerics.schemes.march'}
    assert precompile.callees(table['numerics.newton._newton'], table) >= {
        'numerics.passes._linearise_rk8', 'numerics.sweep.back_substitute'}  # inlined passes
    lists, seconds = precompile.schedule(2)
    assert sorted(lists[0] + lists[1]) == sorted(order) and all(lists)
    assert seconds < sum(entry[3] for entry in precompile.KERNELS)


BUILT = ('import sys; sys.dont_write_bytecode = True; from climb_planner import _jit, precompile; '
         'print(_jit.CACHE_DIRECTORY); print(precompile.why_compiled())')


@needs_numba
def test_the_built_cache_loads_wherever_the_package_is_installed(tmp_path):
    """What ``setup.py`` builds is loaded from any copy of the same sources, compiling nothing.

    A copy with edited sources, or whose cache is for another CPU, or a user who
    sets ``NUMBA_CACHE_DIR``, uses the user cache instead, and says why.
    """
    built = copy_package(tmp_path / 'build')
    env = {'NUMBA_CACHE_DIR': '', 'XDG_CACHE_HOME': str(tmp_path / 'user')}
    probe(built.parent, 'from climb_planner.precompile import main; main()',
          CLIMB_PLANNER_BUILD_KERNELS='1', **env)
    key = probe(built.parent, KEY, **env).split()[0]
    assert [path.name for path in (built / '_kernels').iterdir()] == [key]
    installed = tmp_path / 'site-packages' / 'climb_planner'
    shutil.copytree(built, installed)                 # what pip and colcon's install do
    site = tmp_path / 'site'
    site.mkdir()
    (site / 'sitecustomize.py').write_text(RECORD_COMPILES)
    record = tmp_path / 'record'
    record.mkdir()
    solve = ('precompile.precompile(); from climb_planner import solve_climb; '
             'solve_climb(35000.0, 960.0, 40.0); print(precompile.why')
    out = probe(installed.parent, BUILT.replace('print(precompile.why', solve),
                PYTHONPATH=str(site), COMPILE_RECORD=str(record), **env)
    assert out.split('\n') == [str(installed / '_kernels' / key), 'None']
    compiled = [name for file in record.glob('*.json') for name in json.loads(file.read_text())
                if name.startswith('climb_planner.')]
    assert compiled == []
    assert not (tmp_path / 'user').exists() or not list((tmp_path / 'user').rglob('*.nbi'))

    mine = str(tmp_path / 'mine')
    folder, why = probe(installed.parent, BUILT, NUMBA_CACHE_DIR=mine).split('\n')
    assert folder.startswith(mine) and why == 'NUMBA_CACHE_DIR is set'
    marker, = (installed / '_kernels' / key).glob('complete-*')
    marker.rename(marker.with_name('complete-0123456789ab'))
    folder, why = probe(installed.parent, BUILT, **env).split('\n')
    assert folder.startswith(str(tmp_path / 'user')) and 'for another CPU' in why
    with open(installed / 'numerics' / 'model.py', 'a') as stream:
        stream.write('\n# edited\n')
    folder, why = probe(installed.parent, BUILT, **env).split('\n')
    assert folder.startswith(str(tmp_path / 'user')) and 'of other sources' in why
    shutil.rmtree(installed / '_kernels')
    assert probe(installed.parent, BUILT, **env).split('\n')[1] == \
        'none were built with this install'


def test_the_user_cache_keeps_the_most_recently_used_keys(tmp_path):
    """Folders of other keys beyond ``KEPT_CACHES`` go, the least recently used first."""
    root = tmp_path / 'user' / 'climb_planner'
    others = [f'{k:016x}' for k in range(5)]
    for age, name in enumerate(others):
        (root / name).mkdir(parents=True)
        (root / name / 'kernel.nbi').write_text('')
        os.utime(root / name, (1e9 - age * 1000.0,) * 2)    # others[0]: the most recent
    package = copy_package(tmp_path / 'install')
    folder = probe(package.parent, KEY, NUMBA_CACHE_DIR='',
                   XDG_CACHE_HOME=str(tmp_path / 'user')).split()[1]
    kept = sorted(path.name for path in root.iterdir())
    assert kept == sorted([pathlib.Path(folder).name] + others[:_jit.KEPT_CACHES - 1])
