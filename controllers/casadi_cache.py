"""CasADi NLP solvers with their functions compiled to C once and cached on disk.

An ``nlpsol`` evaluates its NLP functions (objective, constraints, their Jacobian and the
Hessian of the Lagrangian) in CasADi's virtual machine unless they are JIT-compiled. Compiling
takes seconds (about 10 s for the default NMPC, ``-O1``), so doing it in every process would
cost more than it saves; :func:`cached_nlpsol` compiles once per *problem* and keeps the result:

* key: SHA-256 of the CasADi version, the solver plugin, its options, the compiler and flags,
  and the serialized NLP expression graph. Whatever differs in the problem gives a new key; the
  numbers that change between runs (initial state, path, obstacles, model, weights) are NLP
  parameters, not constants, so the defaults need one entry per (horizon, number of obstacles);
* entry: ``<cache>/nlpsol/<name>-<key>/`` with the compiled shared objects and ``solver.casadi``
  (the solver serialized with ``jit_serialize="link"``, i.e. pointing at those objects),
  written last and atomically: an entry without it is incomplete and rebuilt;
* an exclusive file lock (POSIX ``fcntl``) around check-and-build, so that the workers of a
  campaign starting together compile once, not once each;
* a cache entry that fails to load (deleted objects, another CasADi build) is removed and
  rebuilt with a warning.

The cache directory is ``$SHIPGNC_CACHE_DIR``, else ``$XDG_CACHE_HOME/shipgnc``, else
``~/.cache/shipgnc``. The C compiler is ``$CC``, else ``gcc``, ``cc`` or ``clang`` on the PATH;
with none, or one that fails to compile, ``jit="auto"`` falls back to the virtual machine (same
results up to rounding, about twice the solve time) with a warning, and ``jit=True`` raises.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import time
import warnings
from pathlib import Path

import casadi as ca

JIT_FLAGS = ("-O1",)  # the NMPC solve 1.5x faster than with -O0; -O2 compiled 2-3x longer for no gain
JIT_MODES = (True, False, "auto")
JIT_NAME = "shipgnc_jit_nlp"  # prefix of CasADi's generated C sources
_warned_no_compiler = False


def cache_dir() -> Path:
    """Root of the on-disk cache (see the module docstring for the environment variables)."""
    env = os.environ.get("SHIPGNC_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "shipgnc"


def c_compiler() -> str | None:
    """Absolute path of the C compiler used for JIT (``$CC``, gcc, cc, clang), or None."""
    for name in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["gcc", "cc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


def _key(name: str, plugin: str, nlp: dict, opts: dict, compiler: str, flags) -> str:
    graph = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize()
    text = json.dumps({"casadi": ca.__version__, "name": name, "plugin": plugin, "compiler": compiler,
                       "flags": list(flags), "opts": opts}, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode() + b"\0" + graph.encode()).hexdigest()[:24]


@contextlib.contextmanager
def _locked(path: Path):
    """Exclusive lock on ``path`` (no-op where fcntl is unavailable)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def cached_nlpsol(name: str, plugin: str, nlp: dict, opts: dict, jit: bool | str = "auto",
                  flags=JIT_FLAGS) -> tuple[ca.Function, str]:
    """``ca.nlpsol(name, plugin, nlp, opts)``, compiled and cached when ``jit`` allows.

    Returns ``(solver, source)`` with source ``"vm"`` (not compiled), ``"compiled"`` (built now
    and stored) or ``"cache"`` (loaded from disk, no compilation).
    """
    global _warned_no_compiler
    if jit not in JIT_MODES:
        raise ValueError(f"jit must be True, False or 'auto', got {jit!r}")
    if jit is False:
        return ca.nlpsol(name, plugin, nlp, opts), "vm"
    compiler = c_compiler()
    if compiler is None:
        if jit is True:
            raise RuntimeError("jit=True needs a C compiler: set CC or install gcc/clang (or use jit='auto' / False)")
        if not _warned_no_compiler:
            warnings.warn("no C compiler found (CC, gcc, cc, clang): NLP functions run in CasADi's virtual "
                          "machine, about twice as slow", RuntimeWarning, stacklevel=3)
            _warned_no_compiler = True
        return ca.nlpsol(name, plugin, nlp, opts), "vm"
    root = cache_dir() / "nlpsol"
    root.mkdir(parents=True, exist_ok=True)
    key = _key(name, plugin, nlp, opts, compiler, flags)
    entry = root / f"{name}-{key}"
    marker = entry / "solver.casadi"
    with _locked(root / f"{name}-{key}.lock"):
        if marker.is_file():
            try:
                return ca.Function.load(str(marker)), "cache"
            except RuntimeError as exc:
                warnings.warn(f"cached solver {marker} does not load ({str(exc).splitlines()[0][:120]}); "
                              "rebuilding it", RuntimeWarning, stacklevel=3)
        shutil.rmtree(entry, ignore_errors=True)
        entry.mkdir(parents=True)
        jit_opts = {"jit": True, "compiler": "shell", "jit_name": JIT_NAME, "jit_serialize": "link",
                    "jit_options": {"compiler": compiler, "flags": list(flags), "verbose": False,
                                    "directory": str(entry) + os.sep, "cleanup": False}}
        t0 = time.perf_counter()
        before = set(Path.cwd().glob(JIT_NAME + "*.c"))
        try:
            solver = ca.nlpsol(name, plugin, nlp, {**opts, **jit_opts})
        except RuntimeError as exc:  # the compiler is there but does not work (headers, licence, ...)
            shutil.rmtree(entry, ignore_errors=True)
            if jit is True:
                raise
            warnings.warn(f"compiling the NLP with {compiler} failed ({str(exc).splitlines()[-1][:160]}); "
                          "NLP functions run in CasADi's virtual machine", RuntimeWarning, stacklevel=3)
            return ca.nlpsol(name, plugin, nlp, opts), "vm"
        finally:
            # CasADi's nlpsol also writes each generated source into the working directory and
            # leaves it there; the compiled objects in ``entry`` are all the solver needs
            for leftover in set(Path.cwd().glob(JIT_NAME + "*.c")) - before:
                leftover.unlink(missing_ok=True)
        for leftover in entry.glob("*.o"):
            leftover.unlink()
        tmp = entry / f"solver.casadi.tmp{os.getpid()}"
        solver.save(str(tmp))
        (entry / "build.json").write_text(json.dumps({"name": name, "plugin": plugin, "casadi": ca.__version__,
                                                      "compiler": compiler, "flags": list(flags),
                                                      "compile_s": round(time.perf_counter() - t0, 2)}) + "\n")
        os.replace(tmp, marker)
        return solver, "compiled"


def cache_entries() -> list[dict]:
    """Complete entries of the solver cache: name, key, path, size (bytes) and build record."""
    root = cache_dir() / "nlpsol"
    out = []
    for marker in sorted(root.glob("*/solver.casadi")) if root.is_dir() else []:
        entry = marker.parent
        name, _, key = entry.name.rpartition("-")
        try:
            build = json.loads((entry / "build.json").read_text())
        except (OSError, ValueError):
            build = {}
        out.append({"name": name, "key": key, "path": str(entry),
                    "size_bytes": sum(f.stat().st_size for f in entry.iterdir() if f.is_file()), **build})
    return out


def clear_cache() -> int:
    """Delete every solver-cache entry (and lock file); returns the number of entries removed."""
    root = cache_dir() / "nlpsol"
    if not root.is_dir():
        return 0
    n = 0
    for path in root.iterdir():
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
            n += 1
        else:
            path.unlink(missing_ok=True)
    return n
