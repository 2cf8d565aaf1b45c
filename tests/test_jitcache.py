"""numba's cache folder is keyed by the package source, so an edit never runs stale code."""

import os
import shutil
import subprocess
import sys

from synergrid import _jitcache


def test_digest_changes_with_any_source_file_and_only_then(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(_jitcache.PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    before = _jitcache.source_digest(pkg)
    assert _jitcache.source_digest(pkg) == before
    target = pkg / "devices" / "blocks.py"
    target.write_text(target.read_text() + "\n# edited\n")
    assert _jitcache.source_digest(pkg) != before


def test_digest_ignores_top_layers_without_kernels(tmp_path):
    pkg = tmp_path / "pkg"
    shutil.copytree(_jitcache.PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    before = _jitcache.source_digest(pkg)
    study = pkg / "studies" / "demo.py"
    study.write_text(study.read_text() + "\n# edited\n")
    assert _jitcache.source_digest(pkg) == before
    jitted = pkg / "studies" / "fast.py"
    jitted.write_text("from numba import njit\n")
    assert _jitcache.source_digest(pkg) != before


def _cache_dir_seen(tmp_path, code, **env):
    run_env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    run_env.update(XDG_CACHE_HOME=str(tmp_path), **env)
    out = subprocess.run([sys.executable, "-c", code], env=run_env, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip()


def test_numba_uses_the_keyed_folder_even_when_imported_first(tmp_path):
    want = str(tmp_path / "synergrid" / f"numba-{_jitcache.source_digest()}")
    after = "import synergrid, numba; print(numba.config.CACHE_DIR)"
    before = "import numba, synergrid; print(numba.config.CACHE_DIR)"
    assert _cache_dir_seen(tmp_path, after) == want
    assert _cache_dir_seen(tmp_path, before) == want


def test_a_cache_folder_the_user_chose_is_respected(tmp_path):
    code = "import synergrid, numba; print(numba.config.CACHE_DIR)"
    assert _cache_dir_seen(tmp_path, code, NUMBA_CACHE_DIR=str(tmp_path / "mine")) == \
        str(tmp_path / "mine")


_KERNEL_CALLS = """
import pickle
from numba import njit
from synergrid.devices.blocks import clip
assert clip(2.0, 0.0, 1.0) == 1.0 and clip(-1.0, 0.0, 1.0) == 0.0   # from Python: the twin
assert clip._twin is not None and not clip.signatures                # the kernel not compiled
caller = njit(lambda v: clip(v, 0.0, 1.0))
assert caller(3.0) == 1.0                                            # from compiled code
(cres,) = clip.overloads.values()
lib = cres.library
print(lib.get_pointer_to_function(cres.fndesc.llvm_cpython_wrapper_name) == 0,
      lib.get_pointer_to_function(cres.fndesc.llvm_func_name) != 0,
      pickle.loads(pickle.dumps(clip))(5.0, 0.0, 1.0))
"""


def test_a_kernel_has_no_python_wrapper_and_python_calls_run_its_twin(tmp_path):
    """``_jitcache.kernel``: compiled callers get the function without its CPython
    wrapper (the cold start); a call from Python runs a twin compiled with one, so it
    never reaches the wrapper-less code; a kernel pickles by reference."""
    assert _cache_dir_seen(tmp_path, _KERNEL_CALLS) == "True True 1.0"
