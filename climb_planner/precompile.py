"""Compile, or load from the cache, every kernel any request can reach.

The kernels are declared once, in ``KERNELS``: every kernel numba compiles on
its own (those ``kernel(inline=True)`` makes part of their callers have no
entry), its signatures and its rough compile time. Everything else follows from
that table: the callees of a kernel (``callees``, read from its code), the order
of the compile (a kernel after its callees, whose machine code it then loads
from the cache), and how two processes share a compile (``schedule``).

The package's build runs this (``setup.py``, with ``CLIMB_PLANNER_BUILD_KERNELS``
set: the cache goes beside the installed package, see ``_jit``), so an install
starts by loading. ``python -m climb_planner.precompile`` does the same into the
user cache, e.g. after editing the sources. The node calls ``precompile()``
before it says ``ready``, so no request ever waits for the compiler; where the
cache is not complete for this CPU, it first logs one line saying what is
compiled, where to and about how long it takes.

With an incomplete cache and more than one core, a helper process compiles a
share of the table (``schedule``: each kernel goes to the process that can
start it first, by the rough times) and the two tell each other, a line on a
pipe each, which kernel is in the cache, so that each waits for the callees
the other compiles and no kernel is compiled twice. The helper runs in a
session of its own (a terminal's Ctrl-C reaches the node only) and ends when
this process does, however it ends; ``stop_helper`` ends it at once.
"""

import functools
import os
import subprocess
import sys
import time
import types

from . import _jit
from ._jit import CACHE_DIRECTORY, numba, PACKAGE_DIRECTORY

#: The signatures of Newton's passes (``passes``): a plan, its step, the constants,
#: h0, V0, x0, the sweep's m and z, the residual and the sizes.
_PASS = 'f8[:, ::1], f8, f8[::1], f8, f8, f8, f8[:, ::1], f8[:, ::1], f8[::1], f8[::1]'
#: rk8's step (``schemes``), for a literal linearise flag.
_RK8_STEP = 'f8[::1], f8, f8[::1], f8[::1], f8[:, ::1], f8[::1], literal({}), f8[:, ::1]'

#: Every kernel compiled on its own, callees before their callers: (module, name,
#: signatures, rough seconds to compile it with its callees in the cache, on one core
#: of a quiet 2-core machine). ``test_kernel_cache`` checks that no request compiles
#: any other kernel, or any of these after ``precompile``, and that the order holds.
KERNELS = (
    ('numerics.model', 'rhs_and_jacobian', ('f8, f8, f8, f8[::1]',), 0.5),
    ('numerics.schemes', '_scaled', ('f8, UniTuple(f8, 4)',), 0.1),
    ('numerics.schemes', '_finish', ('f8[::1], UniTuple(f8, 4), f8[:, ::1], f8[::1]',), 0.1),
    ('numerics.schemes', '_add_scaled', ('UniTuple(f8, 4), f8, UniTuple(f8, 4)',), 0.1),
    ('numerics.schemes', '_times', ('UniTuple(f8, 3), UniTuple(f8, 3), UniTuple(f8, 3), '
                                    'UniTuple(f8, 3)',), 0.1),
    ('numerics.schemes', 'rk8_step', (_RK8_STEP.format(True), _RK8_STEP.format(False),
                                      _RK8_STEP.format(2)), 1.2),
    ('numerics.schemes', '_rk4_call',
     ('f8[::1], f8, f8[::1], f8[::1], f8[:, ::1], f8[::1], i8, f8[:, ::1]',), 0.6),
    ('numerics.schemes', 'march',
     ('i8, f8, f8, f8, f8, f8, i8, f8[::1], boolean, f8[:, ::1]',), 0.8),
    ('numerics.schemes', 'prolong_rk8', ('f8[:, ::1], f8[:, ::1], f8, f8[::1]',), 0.3),
    ('numerics.resolve', '_root', ('i8, f8, f8, f8, f8, i8, f8[::1], f8, f8, f8, boolean, f8, '
                                   'f8[:, ::1], boolean',), 0.4),
    ('numerics.shooting', '_run',
     ('i8, i8, f8[:, ::1], f8[::1], i8, f8[:, ::1], f8[:, ::1]',), 5.2),
    ('numerics.sweep', 'forward_step',
     ('i8, f8[:, ::1], f8[::1], f8, f8, f8, f8[:, ::1], f8[:, ::1]',), 0.5),
    ('numerics.sweep', 'back_substitute',
     ('f8[:, ::1], f8[:, ::1], f8, f8, f8, f8, f8[:, ::1], f8[::1]',), 0.2),
    ('numerics.passes', '_relative_max', ('f8[::1], f8[::1]',), 0.1),
    ('numerics.passes', '_linearise_euler', (_PASS,), 1.1),
    ('numerics.passes', '_residual_euler', (_PASS,), 0.6),
    ('numerics.passes', '_linearise_rk4', (_PASS,), 1.1),
    ('numerics.passes', '_residual_rk4', (_PASS,), 0.7),
    ('numerics.passes', '_linearise_rk8', (_PASS,), 0.6),
    ('numerics.passes', '_residual_rk8', (_PASS,), 0.4),
    ('numerics.newton', '_newton', ('i8, f8[:, ::1], f8, f8[::1], f8, f8, f8, f8, f8, f8, i8, '
                                    'f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[::1], '
                                    'f8[::1]',), 1.7),
    ('numerics.accuracy', '_sizes', ('f8[:, ::1], f8[::1]',), 0.1),
    ('numerics.accuracy', '_relative_difference',
     ('f8[:, ::1], f8[:, ::1], f8[:, ::1], i8, f8[::1]',), 0.2),
    ('numerics.guess', '_straight_line', ('f8[:, ::1], f8, f8, f8, f8, f8, f8',), 0.3),
    ('numerics.guess', '_interpolate', ('f8[:, ::1], f8[:, ::1], i8',), 0.5),
    ('ros.poses', '_fill_indices', ('i8[::1], i8',), 0.1),
    ('ros.poses', '_fill_poses',
     ('f8[::1], f8[::1], f8[::1], f8[::1], i8[::1], i8, i8[:, ::1], f8[:, ::1]',), 0.2),
)

#: Whether this process has run ``precompile`` to the end.
_done = False
#: The helper process while one runs (``stop_helper`` ends it).
_running_helper = None


def _name(entry):
    return f'{entry[0]}.{entry[1]}'


def dispatchers():
    """Return {table name: numba dispatcher} for ``KERNELS`` (imports their modules)."""
    import importlib
    return {_name(entry): getattr(importlib.import_module(f'climb_planner.{entry[0]}'), entry[1])
            for entry in KERNELS}


def _referenced(function):
    """Yield the objects ``function``'s code names: its globals and their modules' attributes."""
    codes, names = [function.__code__], set()
    while codes:
        code = codes.pop()
        names.update(code.co_names)
        codes.extend(const for const in code.co_consts if hasattr(const, 'co_names'))
    scope = function.__globals__
    for name in names:
        if name in scope:
            yield scope[name]
        for value in list(scope.values()):
            if isinstance(value, types.ModuleType) and hasattr(value, name):
                yield getattr(value, name)


def callees(dispatcher, table):
    """Return the table names of the kernels ``dispatcher`` calls (through inlined ones too)."""
    by_function = {kernel.py_func: name for name, kernel in table.items()}
    found, seen, pending = set(), set(), [dispatcher.py_func]
    while pending:
        for value in _referenced(pending.pop()):
            function = getattr(value, 'py_func', None)
            if function is None or function in seen or value is dispatcher:
                continue
            seen.add(function)
            if value.targetoptions.get('inline') == 'always':
                pending.append(function)
            elif function in by_function:
                found.add(by_function[function])
    return found


@functools.lru_cache(maxsize=None)
def call_graph():
    """Return {table name: the table names of its callees} (``callees``), read once."""
    table = dispatchers()
    return {name: callees(kernel, table) for name, kernel in table.items()}


def schedule(workers):
    """Split ``KERNELS`` between ``workers`` processes; return their lists and the seconds.

    In table order, each kernel goes to the process that can start it first:
    once that process is free and every callee is compiled, by the rough times.
    Each process compiles its list in order, waiting for the callees the others
    compile; a kernel only ever waits for kernels that start before it, so no
    two wait for each other.
    """
    graph, free, finish = call_graph(), [0.0] * workers, {}
    lists = [[] for _ in range(workers)]
    for entry in KERNELS:
        name = _name(entry)
        ready = max((finish[callee] for callee in graph[name]), default=0.0)
        worker = min(range(workers), key=lambda w: max(free[w], ready))
        finish[name] = free[worker] = max(free[worker], ready) + entry[3]
        lists[worker].append(name)
    return lists, max(free)


def _compile(name, table, signatures):
    """Compile kernel ``name`` for each of its signatures (or load it from the cache)."""
    from numba.core import sigutils
    for signature in signatures[name]:
        table[name].compile(sigutils.normalize_signature(f'({signature},)')[0])


def _run_list(mine, wait, announce):
    """Compile ``mine`` in order: each after ``wait(its callees)``, then ``announce`` it."""
    table, graph = dispatchers(), call_graph()
    signatures = {_name(entry): entry[2] for entry in KERNELS}
    for name in mine:
        wait(graph[name])
        _compile(name, table, signatures)
        announce(name)


def _helper():
    """Body of the helper process: the second list of ``schedule(2)``.

    It hears, a line each on stdin, which kernels the node's process has
    compiled, says the same of its own on stdout, and ends at once when stdin
    closes (the node's process ended).
    """
    import queue
    import threading
    heard, done, lines = set(), set(), queue.Queue()

    def listen():
        for line in sys.stdin:
            lines.put(line.strip())
        os._exit(0)
    threading.Thread(target=listen, daemon=True).start()

    def wait(needed):
        while not needed <= heard | done:
            heard.add(lines.get())

    def announce(name):
        done.add(name)
        print(name, flush=True)
    _run_list(schedule(2)[0][1], wait, announce)


#: The helper's code: this very package, whatever the working directory.
_HELPER_CODE = """
import signal, sys
signal.signal(signal.SIGINT, signal.SIG_DFL)
sys.path.insert(0, {path!r})
from climb_planner.precompile import _helper
_helper()
"""


def _start_helper():
    """Start the helper process, in a session of its own; return it, or None."""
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
        stream.write(f'every kernel of this key is cached, for CPU {_jit.cpu_name()}\n')
    os.replace(partial, marker)


def why_compiled():
    """Return why the kernels built with the package are not the ones loaded, or None."""
    built = os.path.join(_jit.BUILT_DIRECTORY, _jit.cache_key())
    if CACHE_DIRECTORY == built:
        return None
    if os.environ.get('NUMBA_CACHE_DIR'):
        return 'NUMBA_CACHE_DIR is set'
    if not os.path.isdir(_jit.BUILT_DIRECTORY):
        return 'none were built with this install'
    if not os.path.isdir(built):
        return ('the built ones are of other sources (edited since the build, '
                'or another numba or Python)')
    if any(name.startswith('complete-') for name in os.listdir(built)):
        return f'the built ones are for another CPU (this one is {_jit.cpu_name()})'
    return 'their build did not finish'


def precompile(log=None):
    """Make every kernel ready in this process; return the seconds it took.

    Where the cache is not complete for this CPU, ``log`` (if given) first gets
    one line: what is compiled, where to, why, and about how long it takes.
    Without numba (or with ``NUMBA_DISABLE_JIT=1``) there is nothing to compile;
    a second call has nothing left to do either.
    """
    global _done
    started = time.perf_counter()
    if _done or numba is None or numba.config.DISABLE_JIT:
        return 0.0
    marker = None if CACHE_DIRECTORY is None else _jit.marker(CACHE_DIRECTORY)
    complete = marker is not None and os.path.exists(marker)
    workers = 1 if complete or (os.cpu_count() or 1) < 2 else 2
    lists, seconds = schedule(workers)
    if not complete and log is not None:
        reason = why_compiled()
        log(f'compiling {len(KERNELS)} kernels into {CACHE_DIRECTORY or "memory (no cache)"}'
            f'{f" ({reason})" if reason else ""}: about {seconds:.0f} s on {workers} '
            f'core{"s" if workers > 1 else ""} of a 2-core machine')
    helper = _start_helper() if workers > 1 else None
    theirs = set(lists[1]) if helper is not None else set()
    heard = set()

    def wait(needed):
        while needed & theirs - heard:
            line = helper.stdout.readline()
            if not line:                # the helper died: what it did not do is done here
                theirs.clear()
            heard.add(line.strip())

    def announce(name):
        if helper is not None:
            try:
                helper.stdin.write(name + '\n')
                helper.stdin.flush()
            except OSError:
                pass
    try:
        mine = lists[0] if helper is not None else [name for part in lists for name in part]
        _run_list(mine, wait, announce)
        if helper is not None:
            wait(set(lists[1]))         # then load them (or compile what the helper did not)
            _run_list(lists[1], lambda needed: None, lambda name: None)
    finally:
        stop_helper()
    if marker is not None and not complete:
        _write_marker(marker)
    _done = True
    return time.perf_counter() - started


def main():
    """Entry point of ``python -m climb_planner.precompile``."""
    if _jit.INTERPRETED_BECAUSE:
        print(f'climb_planner kernels: nothing to compile ({_jit.INTERPRETED_BECAUSE})')
        return
    seconds = precompile(log=print)
    print(f'climb_planner kernels ready in {seconds:.2f} s; cache: {CACHE_DIRECTORY}')


if __name__ == '__main__':
    main()
