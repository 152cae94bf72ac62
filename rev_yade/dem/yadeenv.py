"""Import YADE safely: one OpenMP thread (``REV_YADE_OMP_THREADS`` = k for k; read once, at the
import: benchmarks only, the pool's workers are single-thread), no stdout banner, works in spawn
children. ``malloc_preload``: the allocator of a worker process."""
from __future__ import annotations

import os
import sys
import sysconfig

_LIB = f"/usr/lib/{sysconfig.get_config_var('MULTIARCH') or 'x86_64-linux-gnu'}"   # this machine's multiarch
#: YADE's Python modules: $YADE_PY, else Debian's yade-double
YADE_PY = os.environ.get("YADE_PY") or f"{_LIB}/yade-double/py"
MALLOC_ENV = "REV_YADE_MALLOC"
MALLOCS = {"jemalloc": f"{_LIB}/libjemalloc.so.2", "system": None}
_mods = None


def malloc_preload(environ=os.environ) -> dict:
    """``{"LD_PRELOAD": ...}`` for a process that will run YADE scenes: $REV_YADE_MALLOC names the
    allocator, "jemalloc" (the default), "system" (glibc's: ``{}``) or the path of a malloc library;
    an LD_PRELOAD already set is kept after it. jemalloc's size-class slabs keep a reloaded scene's
    bodies and interactions together in memory: the same arithmetic, 1.1-1.2 x more particle-steps
    per CPU second at 3000-7000 spheres (docs/rev_yade_results.md, "DEM step cost"). ``{}`` when
    the default's library is missing; ValueError for a name or path that is not there."""
    name = environ.get(MALLOC_ENV)
    lib = MALLOCS.get(name or "jemalloc", name)
    if lib is None or (not name and not os.path.isfile(lib)):
        return {}
    if not os.path.isfile(lib):
        raise ValueError(f"{MALLOC_ENV}={name!r}: no such library {lib!r} (\"jemalloc\", \"system\" or the path "
                         f"of a malloc library; jemalloc: apt-get install libjemalloc2)")
    return {"LD_PRELOAD": os.pathsep.join(p for p in (lib, environ.get("LD_PRELOAD")) if p)}


def load():
    """Return a namespace with O, utils, pack, wrapper classes, Vector3, Matrix3 (imported once)."""
    global _mods
    if _mods is not None:
        return _mods
    os.environ["OMP_NUM_THREADS"] = str(max(1, int(os.environ.get("REV_YADE_OMP_THREADS", "1"))))
    import builtins
    import __main__
    if not isinstance(getattr(__main__, "__builtins__", builtins), type(builtins)):
        __main__.__builtins__ = builtins  # spawn children: yade's import expects a module here
    if "yade" not in sys.modules:   # under a yade executable (launcher "yade") its own YADE is imported already
        if not os.path.isdir(YADE_PY):
            raise ImportError(f"YADE's Python modules not found in {YADE_PY} (apt-get install yade, or set YADE_PY)")
        if YADE_PY not in sys.path:
            sys.path.insert(0, YADE_PY)
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        import yade  # noqa: F401  (prints a banner on fd 1)
        from yade import O, utils, pack, wrapper
        from yade.minieigenHP import Matrix3, Vector3
        sys.stdout.flush()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)

    class Y:
        pass
    y = Y()
    y.O, y.utils, y.pack, y.w, y.Matrix3, y.Vector3 = O, utils, pack, wrapper, Matrix3, Vector3
    _mods = y
    return y
