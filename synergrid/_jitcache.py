"""Where numba keeps synergrid's compiled machine code.

numba's ``cache=True`` decides whether a cached compilation is still valid from the
timestamp of the file that defines the jitted function only.  synergrid's compiled step
calls jitted functions of other modules (machine, exciter, controller blocks) and freezes
module-level constants it reads, so after an edit of one of those a stale compilation
could run silently.  Keying the cache folder by a digest of the source that compiled
code can depend on makes every such edit start from a fresh cache, while an unchanged
installation keeps reusing its compilations across processes.

The top layers (command line, studies, tuning, analysis, learning, environments, plots)
sit above every compiled kernel: the one-way import rule means no kernel can read their
code, so their files are left out of the digest unless they use numba themselves, and
editing a study or a CLI command does not throw the compiled engine away.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


#: Layers above every compiled kernel (sub-packages or modules of the package root).
HOST_ONLY = frozenset({"cli", "studies", "tuning", "analysis", "learning", "envs", "plots.py"})


def _kernel_relevant(path: Path, root: Path) -> bool:
    if path.relative_to(root).parts[0] not in HOST_ONLY:
        return True
    return b"numba" in path.read_bytes()


def source_digest(root: Path = PACKAGE) -> str:
    """A short digest of the ``.py`` files under ``root`` that compiled code can depend on.

    Every file below the top layers counts (names and contents); a file of a top layer
    (:data:`HOST_ONLY`) counts only if it uses numba itself.
    """
    h = hashlib.sha1()
    for path in sorted(p for p in root.rglob("*.py") if _kernel_relevant(p, root)):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """The user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``) for synergrid."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "synergrid"


def configure() -> None:
    """Point numba's cache at a folder keyed by the source digest.

    A ``NUMBA_CACHE_DIR`` the user set is respected.  Works whether or not numba has
    been imported already (its ``config.CACHE_DIR`` is read when a function is cached).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    folder = str(cache_root() / f"numba-{source_digest()}")
    os.environ["NUMBA_CACHE_DIR"] = folder
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = folder


def kernel(function=None, **options):
    """``njit(cache=True, **options)`` for a kernel that compiled code calls.

    numba gives every compiled function a CPython wrapper (which unboxes every array of
    every named-tuple argument) and a C wrapper, and optimises and emits both, even for a
    function that is only ever called, and inlined, from other compiled code: about a
    fifth of a cold start (docs/performance.md, "Cold start").  A kernel is compiled
    without them.  A call from Python goes to a twin of the same function compiled the
    usual way on first use (its own cache files, so the two never share a compilation),
    which is what tests and host-side callers get; the kernel itself only runs inside
    compiled callers.
    """
    if function is None:
        return lambda f: kernel(f, **options)
    dispatcher = _kernel_class()(function, targetoptions={
        "nopython": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True, **options})
    dispatcher.enable_caching()
    return dispatcher


def guard(absent=None):
    """A kernel for a device type a case may lack, chosen when its caller compiles.

    The decorated function (compiled as a :func:`kernel`) runs only where its first
    argument is not None.  Where it is None the call is the constant ``absent`` (None,
    0.0, 0, False or a tuple of floats), emitted in place by the caller's compilation:
    the guard is a numba intrinsic that picks by the argument's type, so a device type
    the case lacks costs no compilation at all (each dispatcher that compiles to nothing
    still costs a compilation, docs/performance.md, "Cold start"), while a case that has
    it calls the compiled body as before.  Compiled callers only.
    """
    def wrap(body):
        import inspect

        import numba
        from numba.core import types
        from numba.extending import intrinsic

        params = list(inspect.signature(body).parameters)
        compiled = kernel(body, _nrt=False)
        constant = numba.typeof(absent)

        def typer(typingctx, *args):
            if isinstance(args[0], types.NoneType):
                def emit_constant(context, builder, sig, values):
                    if absent is None:
                        return context.get_dummy_value()
                    return context.get_constant_generic(builder, sig.return_type, absent)
                return constant(*args), emit_constant
            callee = types.Dispatcher(compiled)
            sig = callee.get_call_type(typingctx, args, {})

            def call(context, builder, sig, values):
                return context.get_function(callee, sig)(builder, values)
            return sig, call

        names = ", ".join(params)
        scope = {"TYPER": typer}
        exec(f"def {body.__name__}(typingctx, {names}):\n"              # noqa: S102
             f"    return TYPER(typingctx, {names})\n", scope)
        function = scope[body.__name__]
        for name in ("__qualname__", "__module__", "__doc__"):
            setattr(function, name, getattr(body, name))
        guarded = intrinsic(function)
        guarded.kernel = compiled
        return guarded
    return wrap


def _python_twin(dispatcher):
    """The function of ``dispatcher`` compiled with its wrappers, under another qualified
    name (numba's cache files are named by it)."""
    import types

    from numba import njit

    f = dispatcher.py_func
    twin = types.FunctionType(f.__code__, f.__globals__, f.__name__, f.__defaults__,
                              f.__closure__)
    twin.__qualname__ = f"{f.__qualname__}_from_python"
    twin.__kwdefaults__, twin.__module__, twin.__doc__ = f.__kwdefaults__, f.__module__, \
        f.__doc__
    options = {k: v for k, v in dispatcher.targetoptions.items()
               if k not in ("nopython", "no_cpython_wrapper", "no_cfunc_wrapper")}
    return njit(cache=True, **options)(twin)


_KERNEL_CLASS = None


def _kernel_class():
    """numba's dispatcher class with Python calls routed to the twin (built on first use,
    so importing synergrid does not import numba)."""
    global _KERNEL_CLASS
    if _KERNEL_CLASS is None:
        from numba.core.registry import CPUDispatcher

        class Kernel(CPUDispatcher):
            _twin = None

            def __call__(self, *args, **kwargs):
                if self._twin is None:
                    self._twin = _python_twin(self)
                return self._twin(*args, **kwargs)

        _KERNEL_CLASS = Kernel
    return _KERNEL_CLASS
