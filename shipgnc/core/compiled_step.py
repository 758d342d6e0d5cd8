"""The plant's RK4 step compiled to C once per parameter set and cached on disk.

A plant's :meth:`~shipgnc.models.base.SymbolicPlant.step_function` is a CasADi ``Function``
evaluated in CasADi's virtual machine (about 2.5 us a step for ``tanker-model``). Generated as C
and compiled it costs about 0.5 us, and its ``.map(n)`` steps ``n`` ships for about 0.5 us each,
which is what the batched simulator (:mod:`shipgnc.core.batch_simulator`) is built on.

* **Memo per parameter set.** :func:`step_for` keeps one :class:`StepEntry` per (plant, h,
  substeps), keyed by the plant's *value* (plants are frozen dataclasses), so a campaign that
  rebuilds equal plants in every task builds the symbolic step once per process.
* **Disk cache.** ``<cache>/compiled/<name>-<key>.so``, key = SHA-256 of the CasADi version,
  the compiler, the flags and the serialized step graph (the plant's parameters are constants
  in it, so every parameter set is its own entry). Written under an exclusive ``fcntl`` lock,
  built in a temporary file and renamed, so concurrent workers compile once and a kill never
  leaves a half-written library. The cache directory is ``$SHIPGNC_CACHE_DIR``, else
  ``$XDG_CACHE_HOME/shipgnc``, else ``~/.cache/shipgnc``, the same rule as the NMPC's solver
  cache (:mod:`shipgnc.controllers.casadi_cache`, which the kernel may not import).
* **When to compile.** A compile costs about 0.3 s and saves about 2 us a step, so it pays
  after some 150 runs of 1 200 steps. ``mode="auto"`` loads a cached library whenever one
  exists and compiles only when the caller expects enough steps (``expected_steps`` at least
  :data:`COMPILE_AFTER_STEPS`, counted over every use of the entry in this process): a sweep
  over many plant parameter sets stays in the virtual machine, a campaign on one plant
  compiles once. ``mode=True`` compiles now; ``mode=False`` never compiles.
* No C compiler, or a compiler that fails: the virtual machine, with one warning.

Flags ``-O3 -ffp-contract=off`` without ``-march=native`` or ``-ffast-math``: portable across the
nodes of a cluster sharing one cache, and bitwise equal to the virtual machine in our tests.
``-ffp-contract=off`` forbids fused multiply-adds, which GCC otherwise emits wherever the target
has them (aarch64, or x86-64 with FMA flags), and which round once where the virtual machine
rounds twice. A build is announced on stderr (one line; the library is cached afterwards).
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import casadi as ca

COMPILE_FLAGS = ("-O3", "-ffp-contract=off")
#: steps (summed over uses in one process) after which ``mode="auto"`` compiles
COMPILE_AFTER_STEPS = 200_000
#: ship-steps of one entry after which ``mode="auto"`` builds its lane step (about 2 s to build,
#: about 0.2 us saved a ship-step)
LANES_AFTER_STEPS = 10_000_000
COMPILE_MODES = (True, False, "auto")
#: ships a compiled batch step advances in one C loop (the batched simulator pads to a multiple)
BATCH_CHUNK = 16


def cache_dir() -> Path:
    """Root of the on-disk cache (``$SHIPGNC_CACHE_DIR``, ``$XDG_CACHE_HOME/shipgnc``, ``~/.cache/shipgnc``)."""
    env = os.environ.get("SHIPGNC_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "shipgnc"


def c_compiler() -> str | None:
    """Absolute path of the C compiler (``$CC``, gcc, cc, clang), or None."""
    for name in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["gcc", "cc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


@contextlib.contextmanager
def _locked(path: Path):
    import fcntl
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def compiled_function(fn: ca.Function, *, build: bool = True, what: str = "the RK4 step",
                      fallback: str = "the RK4 step runs in CasADi's virtual machine") -> ca.Function | None:
    """The compiled twin of ``fn`` (same name, inputs and outputs), from the disk cache or built now.

    Parameters
    ----------
    fn : casadi.Function
        A function of numeric inputs (no free symbols).
    build : bool
        Compile when the cache has no entry; with False only a cached library is returned.
    what, fallback : str
        What is compiled and what happens without it, for the announcement and the warnings.

    Returns
    -------
    casadi.Function or None
        The external function, or None when none is cached (``build=False``), there is no C
        compiler or the compiler failed (a warning says so).
    """
    name = fn.name()

    def write_source(tmp: str) -> str:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(fn)
        return gen.generate(tmp + os.sep)  # into the scratch folder, not the working directory

    return cached_library(name, fn.serialize(), write_source, lambda lib: ca.external(name, str(lib)),
                          lambda lib: probe_in_child(_PROBE, name, lib), COMPILE_FLAGS, build=build,
                          what=what, fallback=fallback)


def cached_library(name: str, identity: str, write_source, load, probe, flags: tuple[str, ...], *,
                   build: bool, what: str, fallback: str):
    """``load(path)`` of the shared library ``<cache>/compiled/<name>-<key>.so``, built when missing.

    The key is the SHA-256 of the CasADi version, the compiler, ``flags`` and ``identity`` (the
    text that determines the code). ``write_source(tmp_dir)`` writes the C source and returns
    its path; ``probe(library_path)`` runs the new library in a child process (False: it is not
    installed). Returns None (with a warning naming ``what`` and the ``fallback``) when nothing
    is cached and ``build`` is False, there is no compiler, the cache is not writable or the
    build or probe fails.
    """
    compiler = c_compiler()
    if compiler is None:
        if build:
            warnings.warn(f"no C compiler (CC, gcc, cc, clang): {fallback}", RuntimeWarning, stacklevel=3)
        return None
    text = "\0".join([ca.__version__, compiler, " ".join(flags), identity])
    key = hashlib.sha256(text.encode()).hexdigest()[:24]
    root = cache_dir() / "compiled"
    lib = root / f"{name}-{key}.so"
    # a library is loaded only if its SHA-256 matches the one recorded when it was built and
    # probed (a truncated or patched file would take the process down: bus error, SIGILL)
    if lib.is_file() and _verified(lib):
        try:
            return load(lib)
        except (RuntimeError, OSError):
            pass  # another CasADi build: rebuilt below
    elif lib.is_file() and lib.with_name(lib.name + ".sha256").is_file():
        warnings.warn(f"cached library {lib} does not match its recorded hash (damaged); not loaded"
                      + ("; rebuilding it" if build else ""), RuntimeWarning, stacklevel=3)
    if not build:
        return None
    try:
        root.mkdir(parents=True, exist_ok=True)
        if not os.access(root, os.W_OK | os.X_OK):
            raise PermissionError(f"{root} is not writable")
        lock = _locked(root / f"{name}-{key}.lock")
    except OSError as exc:
        warnings.warn(f"the cache {root} cannot be written ({exc}); {fallback}", RuntimeWarning, stacklevel=3)
        return None
    with lock:
        if lib.is_file() and _verified(lib):
            try:
                return load(lib)
            except (RuntimeError, OSError):
                pass
        print(f"shipgnc: compiling {what} ({name}), once; cached in {root}", file=sys.stderr, flush=True)
        with tempfile.TemporaryDirectory(dir=root) as tmp:
            src = write_source(tmp)
            out = Path(tmp) / "lib.so"
            try:  # an argument list, never a shell; the compiler dies with this process
                proc = subprocess.run([compiler, "-shared", "-fPIC", *flags, src, "-o", str(out), "-lm"],
                                      capture_output=True, text=True, preexec_fn=_die_with_parent, timeout=600)
                failed = proc.returncode != 0 and (proc.stderr.strip().splitlines() or ["?"])[-1][:160]
            except (OSError, subprocess.TimeoutExpired) as exc:
                failed = str(exc)[:160]
            if not failed and not probe(out):
                failed = "the compiled library crashed when probed in a child process"
            if failed:
                warnings.warn(f"compiling {what} with {compiler} failed ({failed}); {fallback}",
                              RuntimeWarning, stacklevel=3)
                return None
            digest = lib.with_name(lib.name + ".sha256")
            digest_tmp = Path(tmp) / "digest"
            digest_tmp.write_text(_sha256(out) + "\n")
            os.replace(digest_tmp, digest)  # recorded first: a kill in between leaves a mismatch, rebuilt
            os.replace(out, lib)
    return load(lib)


_PROBE = ("import sys, casadi as ca\n"
          "f = ca.external(sys.argv[1], sys.argv[2])\n"
          "f.call([ca.DM.zeros(f.sparsity_in(i)) for i in range(f.n_in())])\n")


def probe_in_child(script: str, name: str, lib: Path) -> bool:
    """Run ``script`` (argv: name, library) on the new library in a child process: False if that
    crashes or fails."""
    try:
        res = subprocess.run([sys.executable, "-c", script, name, str(lib)], capture_output=True,
                             preexec_fn=_die_with_parent, timeout=300)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return res.returncode == 0


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _verified(lib: Path) -> bool:
    try:
        return _sha256(lib) == lib.with_name(lib.name + ".sha256").read_text().strip()
    except OSError:
        return False


def _die_with_parent() -> None:
    """``preexec_fn``: SIGKILL when the parent dies (Linux ``PR_SET_PDEATHSIG``; elsewhere a no-op)."""
    try:
        import ctypes
        ctypes.CDLL(None).prctl(1, 9)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


class StepEntry:
    """The RK4 step of one (plant, h, substeps): the VM function and, once compiled, its twin."""

    def __init__(self, plant, h_s: float, substeps: int):
        self.vm = plant.step_function(h_s, substeps)
        self.plant = plant
        self.compiled: ca.Function | None = None
        self.chunk: ca.Function | None = None   # compiled map of BATCH_CHUNK steps
        self._chunk_failed = False
        self.lanes = None                       # the lane step (shipgnc.core.lane_step), once checked
        self._lanes_failed = False
        self._lanes_looked_up = False
        self.steps = 0
        self._looked_up = False
        self._build_failed = False

    def function(self, expected_steps: int, mode: bool | str = "auto") -> ca.Function:
        """The step to use for a run of ``expected_steps`` (ship-)steps under ``mode``."""
        if mode not in COMPILE_MODES:
            raise ValueError(f"compile mode must be True, False or 'auto', got {mode!r}")
        self.steps += int(expected_steps)
        if mode is False:
            return self.vm
        if self.compiled is None and not self._looked_up:
            self._looked_up = True
            self.compiled = compiled_function(self.vm, build=False)
        if self.compiled is None and not self._build_failed and (mode is True or self.steps >= COMPILE_AFTER_STEPS):
            self.compiled = compiled_function(self.vm, build=True)
            self._build_failed = self.compiled is None
        return self.vm if self.compiled is None else self.compiled

    def batch_function(self, n_ships: int, expected_steps: int, mode: bool | str = "auto") -> tuple[ca.Function, int]:
        """The step of ``n_ships`` ships at once and the number of rows it expects (>= n_ships).

        Compiled, it is the lane step of :mod:`shipgnc.core.lane_step` (several ships a vector
        instruction; used only where it equals the compiled single step bit for bit), else a
        compiled map of :data:`BATCH_CHUNK` ships (the loop over ships in C: about 15 % faster
        than mapping the compiled single step in CasADi) mapped over
        ``ceil(n_ships / BATCH_CHUNK)`` chunks; the caller pads its arrays to the returned row
        count. In the virtual machine it is ``vm.map(n_ships)``. Same numbers either way.
        """
        single = self.function(expected_steps, mode)
        if single is self.vm:
            return self.vm.map(n_ships, "serial"), n_ships
        n_chunks = -(-n_ships // BATCH_CHUNK)
        if self.lanes is None and not self._lanes_failed:
            # a cached lane library is taken at once; a new one is built when asked (mode True)
            # or once this entry has stepped LANES_AFTER_STEPS ship-steps (its build, 1-3 s, then
            # pays for itself; a sweep over plant parameter sets builds none)
            build = mode is True or self.steps >= LANES_AFTER_STEPS
            if build or not self._lanes_looked_up:
                from shipgnc.core.lane_step import envelope_samples, lane_function   # it builds on this module
                self._lanes_looked_up = True
                self.lanes = lane_function(self.vm, single, *envelope_samples(self.plant), build=build)
                self._lanes_failed = self.lanes is None and build
        if self.lanes is not None:
            from shipgnc.core.lane_step import LaneStep
            return LaneStep(self.lanes, n_chunks * BATCH_CHUNK), n_chunks * BATCH_CHUNK
        if self.chunk is None and not self._chunk_failed:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")   # the single step compiled: this falls back quietly
                self.chunk = compiled_function(self.vm.map(BATCH_CHUNK, "serial"), build=True)
            self._chunk_failed = self.chunk is None
        if self.chunk is None:
            return single.map(n_ships, "serial"), n_ships
        return self.chunk.map(n_chunks, "serial"), n_chunks * BATCH_CHUNK



@functools.lru_cache(maxsize=64)
def _entry(plant, h_s: float, substeps: int) -> StepEntry:
    return StepEntry(plant, h_s, substeps)


def step_for(plant, h_s: float, substeps: int) -> StepEntry:
    """The memoised :class:`StepEntry` of ``plant`` (by value) for period ``h_s`` and ``substeps``.

    A plant that cannot be hashed (a user's non-frozen class) gets a fresh entry every call.
    """
    try:
        return _entry(plant, float(h_s), int(substeps))
    except TypeError:
        return StepEntry(plant, float(h_s), int(substeps))
