"""The on-disk cache of the simulator kernels compiled for a potential other than the paper's.

numba compiles the kernels of one potential in 15 to 45 s.  The paper's family compiles
:mod:`apfcheck.sim.kernels` itself, which numba caches next to the package; every other
family (``conic``, ``ge-cui``, a user's ``expression``, ...) gets a copy of the kernels built
around its own generated force, and numba's cache is keyed by the source file, not by the
force a copy was built with.  So each potential gets a folder of its own::

    <cache>/kernels/<force SHA-256, 16 hex>-<environment SHA-256, 16 hex>/
        force.py      the generated force source (exactly the text that was hashed)
        kernels.py    a byte copy of apfcheck/sim/kernels.py
        __pycache__/  numba's compiled functions (index and data files)

The environment hash covers the versions of Python, numpy, numba, llvmlite and apfcheck and
the sources of every module compiled into the kernels, so an upgrade never loads stale code;
numba itself checks the file contents and the CPU.  ``<cache>`` is ``$APFCHECK_CACHE_DIR``
when set (an empty value turns the disk cache off), else ``$XDG_CACHE_HOME/apfcheck``, else
``~/.cache/apfcheck``.  A folder that cannot be written means compiling in memory, as
before: the cache only ever saves time, it never changes a result.

This module owns the folder and the loading; :mod:`apfcheck.sim.codegen` decides which
kernels a batch needs, and it must not generate code.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sys
import types
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CACHE_ENV", "KernelCacheInfo", "cache_root", "kernel_cache_info", "kernel_folder",
           "load_kernels"]

#: Environment variable naming the cache folder (empty: no disk cache).
CACHE_ENV = "APFCHECK_CACHE_DIR"

# Modules whose code numba compiles into the kernels (their sources key the folder).
_COMPILED_MODULES = ("apfcheck.sim.kernels", "apfcheck.sim.state",
                     "apfcheck.numerics", "apfcheck.cbf.compiled")
# Cache folder (None: in memory) of each kernels module load_kernels made, by module name.
_FOLDERS: dict[str, Path | None] = {}


@dataclass(frozen=True)
class KernelCacheInfo:
    """How this process got the kernels of one potential.

    Attributes
    ----------
    folder
        The cache folder of this potential, or None when the kernels live in memory only
        (the paper's own family, numba missing, or no writable cache folder).
    loaded
        Compiled functions numba loaded from ``folder`` in this process.
    compiled
        Compiled functions numba had to compile in this process (and saved to ``folder``).
    """

    folder: str | None
    loaded: int
    compiled: int


def cache_root() -> Path | None:
    """The apfcheck cache folder, or None when ``APFCHECK_CACHE_DIR`` is set and empty.

    Examples
    --------
    >>> import os
    >>> old = os.environ.get("APFCHECK_CACHE_DIR")
    >>> os.environ["APFCHECK_CACHE_DIR"] = "/tmp/apf-cache"
    >>> str(cache_root())
    '/tmp/apf-cache'
    >>> os.environ["APFCHECK_CACHE_DIR"] = ""
    >>> cache_root() is None
    True
    >>> _ = os.environ.pop("APFCHECK_CACHE_DIR") if old is None else os.environ.update(
    ...     APFCHECK_CACHE_DIR=old)
    """
    own = os.environ.get(CACHE_ENV)
    if own is not None:
        return Path(own).expanduser().absolute() if own.strip() else None
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    # The XDG spec: a relative XDG_CACHE_HOME is invalid and is ignored.
    base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "apfcheck"


def _environment_digest() -> str:
    import llvmlite
    import numba
    import numpy

    import apfcheck

    sources = {}
    for name in _COMPILED_MODULES:
        mod = sys.modules.get(name) or importlib.import_module(name)
        sources[name] = hashlib.sha256(Path(mod.__file__).read_bytes()).hexdigest()
    env = {"python": sys.version, "numpy": numpy.__version__, "numba": numba.__version__,
           "llvmlite": llvmlite.__version__, "apfcheck": apfcheck.__version__,
           "sources": sources}
    return hashlib.sha256(json.dumps(env, sort_keys=True).encode()).hexdigest()


def kernel_folder(source: str) -> Path | None:
    """The cache folder of the kernels for the generated force ``source`` (not created), or
    None without a cache folder or without numba (nothing to cache then).

    Examples
    --------
    >>> import os
    >>> old = os.environ.get("APFCHECK_CACHE_DIR")
    >>> os.environ["APFCHECK_CACHE_DIR"] = "/tmp/apf-cache"
    >>> folder = kernel_folder("def grad_att(): ...")
    >>> str(folder.parent), len(folder.name)
    ('/tmp/apf-cache/kernels', 33)
    >>> _ = os.environ.pop("APFCHECK_CACHE_DIR") if old is None else os.environ.update(
    ...     APFCHECK_CACHE_DIR=old)
    """
    root = cache_root()
    if root is None or importlib.util.find_spec("numba") is None:
        return None
    force = hashlib.sha256(source.encode("utf-8")).hexdigest()
    return root / "kernels" / f"{force[:16]}-{_environment_digest()[:16]}"


def _prepare(folder: Path, files: dict[str, bytes]) -> bool:
    """Create ``folder`` holding exactly ``files``; False when it cannot be written.

    A file already there with the right bytes is left alone (older numba versions key their
    cache by modification time); anything else is replaced atomically."""
    from apfcheck.fileio import write_atomic

    try:
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            path = folder / name
            try:
                if path.is_file() and path.read_bytes() == data:
                    continue
            except OSError:
                pass
            write_atomic(path, data)
        probe = folder / "__pycache__"
        probe.mkdir(exist_ok=True)
        return os.access(probe, os.W_OK)
    except (OSError, ValueError):
        return False


def _exec_file(name: str, path: Path, force: types.ModuleType | None = None, *,
               on_disk: bool = False) -> types.ModuleType:
    """Execute the file ``path`` as module ``name``; with ``force``, as a copy of the kernels
    built around that force module: ``_FORCE`` and ``_FORCE_ON_DISK`` are set in the new
    module's namespace before its code runs (see :mod:`apfcheck.sim.kernels`), so no state
    outside the copy is touched."""
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    if force is not None:
        mod._FORCE, mod._FORCE_ON_DISK = force, on_disk
    # Registered under its unique name, so numba finds the module a cached function names.
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return mod


def load_kernels(source: str, key: str, in_memory_force: types.ModuleType) -> types.ModuleType:
    """A copy of :mod:`apfcheck.sim.kernels` compiled around the force ``source``.

    From its cache folder when there is one (numba then loads what an earlier process
    compiled, and saves what it compiles); else from the package, compiled in memory around
    ``in_memory_force``.  ``key`` names the modules.  The caller holds the lock that makes
    this run once per process and potential.
    """
    kernels_path = Path(importlib.util.find_spec("apfcheck.sim.kernels").origin)
    folder = kernel_folder(source)
    if folder is not None and not _prepare(folder, {"force.py": source.encode("utf-8"),
                                                     "kernels.py": kernels_path.read_bytes()}):
        folder = None
    if folder is None:
        mod = _exec_file(f"apfcheck.sim._kernels_{key}", kernels_path, in_memory_force)
    else:
        gen = _exec_file(f"apfcheck.sim._force_{key}_file", folder / "force.py")
        mod = _exec_file(f"apfcheck.sim._kernels_{key}", folder / "kernels.py", gen,
                         on_disk=True)
    _FOLDERS[mod.__name__] = folder
    return mod


def kernel_cache_info(kernels: types.ModuleType) -> KernelCacheInfo:
    """Where ``kernels`` (a module :func:`apfcheck.sim.codegen.kernels_for` returned) came
    from, and numba's counts of cache loads and compilations for it in this process.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.sim.codegen import kernels_for
    >>> kernel_cache_info(kernels_for([load_scenario("paper")])).folder is None
    True
    """
    loaded = compiled = 0
    for value in vars(kernels).values():
        stats = getattr(value, "stats", None)
        if stats is not None and hasattr(stats, "cache_hits"):
            loaded += sum(stats.cache_hits.values())
            compiled += sum(stats.cache_misses.values())
    folder = _FOLDERS.get(kernels.__name__)
    return KernelCacheInfo(None if folder is None else str(folder), loaded, compiled)
