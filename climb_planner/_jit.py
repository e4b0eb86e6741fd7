"""Optional compilation of the numerical kernels, and where their machine code is cached.

The kernels are written in the subset of Python that numba compiles. When numba
is installed they are compiled with ``nogil=True`` (a long solve does not stop
other Python threads, e.g. a ROS executor answering parameter requests) and
cached on disk, so that a process loads machine code instead of compiling.
Without numba, or with ``NUMBA_DISABLE_JIT=1``, the very same source runs as
plain Python: slower, identical results.

A cache belongs to one set of sources, wherever they are installed: its folder
is named by ``cache_key()``, a hash of every source file of this package, the
numba version and the Python version (numba itself only notices a change of
the file that defines a kernel, not of a callee inlined from another file), and
its entries do not depend on the folder the sources are in (``_ContentLocator``).
A folder is complete for a CPU when it holds that CPU's marker (``marker()``).
``CACHE_DIRECTORY`` is, in this order:

- ``<package>/_kernels/<key>``, the cache the package's build writes
  (``setup.py`` runs ``precompile`` with ``CLIMB_PLANNER_BUILD_KERNELS`` set),
  when it is complete for this CPU and ``$NUMBA_CACHE_DIR`` is not set;
- ``<root>/climb_planner/<key>``, with ``<root>`` the first writable of
  ``$NUMBA_CACHE_DIR`` (when the user sets it, it wins), ``$XDG_CACHE_HOME`` or
  ``~/.cache``, and the temporary directory. Other keys' folders there are
  pruned: the ``KEPT_CACHES`` most recently used stay;
- None, with no folder writable: the kernels are compiled in every process.
"""

import hashlib
import os
import pathlib
import shutil
import sys
import tempfile

try:
    import numba
    from numba import njit as _njit
    from numba.core import caching as _caching
except ImportError:  # the kernels then run as plain Python (as NUMBA_DISABLE_JIT=1 tests)
    numba = _njit = None

PACKAGE_DIRECTORY = pathlib.Path(__file__).resolve().parent
#: The folder of the caches the package's build writes (one key's, see the module docstring).
BUILT_DIRECTORY = PACKAGE_DIRECTORY / '_kernels'
#: Set (to anything) by the build step: the kernels go to ``BUILT_DIRECTORY``.
BUILD_VARIABLE = 'CLIMB_PLANNER_BUILD_KERNELS'
#: How many keys' caches the user cache keeps: this one and the most recently used others.
KEPT_CACHES = 3

#: Why the kernels run as plain Python (a few hundred times slower), or None: compiled.
INTERPRETED_BECAUSE = ('numba is not installed' if _njit is None else
                       'NUMBA_DISABLE_JIT is set' if numba.config.DISABLE_JIT else None)


def cache_key():
    """Return a short hash of this package's sources, the numba and the Python version."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIRECTORY.rglob('*.py')):
        digest.update(path.relative_to(PACKAGE_DIRECTORY).as_posix().encode() + b'\0'
                      + path.read_bytes() + b'\0')
    digest.update(f'numba {getattr(numba, "__version__", None)} python {sys.version}'.encode())
    return digest.hexdigest()[:16]


def cpu_name():
    """Return the CPU numba compiles for (``NUMBA_CPU_NAME`` if set, else this machine's)."""
    from numba.core.registry import cpu_target
    return cpu_target.target_context.codegen().magic_tuple()[1]


def marker(directory):
    """Return the file that says ``directory`` holds every kernel, for the CPU compiled for.

    Named by a hash of numba's target (triple, CPU name and features): the
    machine code of one CPU is no use on another.
    """
    from numba.core.registry import cpu_target
    target = repr(cpu_target.target_context.codegen().magic_tuple()).encode()
    return os.path.join(directory, 'complete-' + hashlib.sha256(target).hexdigest()[:12])


def _writable(directory):
    """Create ``directory`` if needed; tell whether a file can be written in it."""
    try:
        os.makedirs(directory, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError:
        return False
    return True


def _prune(parent, key, kept):
    """Keep ``parent``'s folder ``key`` and the ``kept - 1`` most recently used others."""
    try:
        os.utime(os.path.join(parent, key))      # used now
        others = [entry for entry in os.scandir(parent)
                  if entry.is_dir(follow_symlinks=False) and entry.name != key]
        others.sort(key=lambda entry: entry.stat(follow_symlinks=False).st_mtime, reverse=True)
    except OSError:
        return
    for entry in others[kept - 1:]:
        shutil.rmtree(entry.path, ignore_errors=True)


def _cache_directory():
    """Return the kernel cache folder (see the module docstring), or None."""
    if _njit is None or numba.config.DISABLE_JIT:
        return None
    key = cache_key()
    built = os.path.join(BUILT_DIRECTORY, key)
    if os.environ.get(BUILD_VARIABLE):
        if not _writable(built):
            raise OSError(f'cannot write the built kernels to {built}')
        _prune(BUILT_DIRECTORY, key, 1)
        return built
    if not os.environ.get('NUMBA_CACHE_DIR') and os.path.exists(marker(built)):
        return built
    roots = [os.environ.get('NUMBA_CACHE_DIR'),
             os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache'),
             os.path.join(tempfile.gettempdir(), f'climb_planner-{os.getuid()}')]
    for root in roots:
        if root and _writable(os.path.join(root, 'climb_planner', key)):
            _prune(os.path.join(root, 'climb_planner'), key, KEPT_CACHES)
            return os.path.join(root, 'climb_planner', key)
    return None


#: Where compiled kernels are cached (None: not cached, or no numba).
CACHE_DIRECTORY = _cache_directory()


if CACHE_DIRECTORY is not None:
    class _ContentLocator(_caching._CacheLocator):
        """Every kernel's entries in ``CACHE_DIRECTORY``, fresh while its key is.

        numba's own locators name a folder by the source file's path and call
        its entries fresh by the file's time stamp, so that a copy of the same
        sources (an install) would compile afresh; the key (``cache_key``)
        already names the sources, and the entries' names the function (module,
        name and line).
        """

        def __init__(self, py_func):
            self._lineno = py_func.__code__.co_firstlineno

        def ensure_cache_path(self):
            os.makedirs(CACHE_DIRECTORY, exist_ok=True)

        def get_cache_path(self):
            return CACHE_DIRECTORY

        def get_source_stamp(self):
            return os.path.basename(CACHE_DIRECTORY)

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            return cls(py_func)

    class _ContentCacheImpl(_caching.CompileResultCacheImpl):
        _locator_classes = [_ContentLocator]

    class _ContentCache(_caching.FunctionCache):
        """numba's cache of compile results, located by ``_ContentLocator``."""

        _impl_class = _ContentCacheImpl

        def save_overload(self, sig, data):
            """Save as numba does; where the folder is read-only, keep the result in memory."""
            try:
                super().save_overload(sig, data)
            except OSError:
                pass


def kernel(function=None, *, inline=False):
    """Compile ``function`` with numba when available, else return it as is.

    ``@kernel(inline=True)`` inlines ``function`` into its callers at numba's IR
    level: for the functions that take another kernel as an argument (the step
    map of a scheme), or whose callers must specialise them on a constant. Other
    helpers stay ordinary kernels, which LLVM inlines into their callers anyway,
    so they run as fast and are compiled once, where IR-level inlining
    deep-copies the callee's IR into every call site and compiles it there.
    """
    if function is None:
        return lambda f: kernel(f, inline=inline)
    if _njit is None:
        return function
    # No C-callable wrapper: no kernel is passed around as a first-class function (those
    # passed to an IR-inlined one are resolved when it is compiled), so none is compiled.
    options = {'nogil': True, 'error_model': 'numpy', 'inline': 'always' if inline else 'never',
               'no_cfunc_wrapper': True}
    dispatcher = _njit(**options)(function)
    if CACHE_DIRECTORY is not None:
        dispatcher._cache = _ContentCache(function)      # what cache=True does, located by us
    return dispatcher
