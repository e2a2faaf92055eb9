"""Where the compiled CPU step is cached on disk, and when a cached copy is
still good.

numba caches each compiled function beside its source file and checks only
that file; the compiled step, though, inlines the force rules of other files.
So every function compiled here shares one stamp, a hash of every source
file whose code it can contain (and of numba's version), and lives in a
folder named after that stamp: a change to any of them recompiles all, and a
cache written by another version of the package is never read (numba reads a
cache's index before it checks its stamp, and an index naming a module that
has since gone cannot even be read).

The folder is the first of these that can be written:

1. ``$NUMBA_CACHE_DIR/pixelsand_ros/`` where that is set;
2. ``__pycache__/`` beside the package (a source checkout, an editable or
   pip install into a writable place, a colcon install);
3. the user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``) under
   ``pixelsand_ros/``.

Where none can be written, compiled code lives in memory only and every
process compiles again; :data:`CACHE` says which, once, in words.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import pickle
import shutil
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: the package's folders and files whose code the compiled step can contain
COMPILED_SOURCES = ("compiled.py", "link_only.py", "model.py", "compile_cache.py", "forces", "backends/cpu")
#: the cache folders' prefix; the rest of the name is the stamp
PREFIX = "compiled-"
#: another stamp's folder not written to for this long (s) is removed (another version of the
#: package may still be running from it before that)
STALE_S = 24 * 3600

log = logging.getLogger("pixelsand_ros")


def source_stamp() -> str:
    """A hash of every source file the compiled step can contain, and of numba's version."""
    import numba
    digest = hashlib.sha256(numba.__version__.encode())
    for entry in COMPILED_SOURCES:
        path = PACKAGE_DIR / entry
        for source in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            digest.update(source.relative_to(PACKAGE_DIR).as_posix().encode())
            digest.update(source.read_bytes())
    return digest.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _candidates() -> list[Path]:
    roots = []
    if os.environ.get("NUMBA_CACHE_DIR"):
        roots.append(Path(os.environ["NUMBA_CACHE_DIR"]) / "pixelsand_ros")
    roots.append(PACKAGE_DIR / "__pycache__")
    try:
        user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    except RuntimeError:    # no home to be found
        return roots
    return roots + [user / "pixelsand_ros"]


@dataclass(frozen=True)
class CacheLocation:
    """Where compiled code is kept: ``path`` (None: in memory only) and a sentence saying so."""

    path: Path | None
    note: str


def locate(stamp: str) -> CacheLocation:
    """The first writable cache folder for this stamp (other stamps' stale folders there are removed)."""
    tried = []
    for root in _candidates():
        folder = root / f"{PREFIX}{stamp}"
        if _writable(folder):
            _remove_stale(root, keep=folder)
            return CacheLocation(folder, f"compiled CPU step cached in {folder}")
        tried.append(str(root))
    note = (f"cannot cache the compiled CPU step ({', '.join(tried)} not writable): it compiles again in every "
            "process; set NUMBA_CACHE_DIR to a writable folder to keep it")
    log.warning(note)
    return CacheLocation(None, note)


def _remove_stale(root: Path, keep: Path) -> None:
    for old in root.glob(f"{PREFIX}*"):
        try:
            stale = old != keep and time.time() - old.stat().st_mtime > STALE_S
        except OSError:
            continue
        if stale:
            shutil.rmtree(old, ignore_errors=True)


def _index_sound(index: Path) -> bool:
    """Whether numba can read ``index`` (as ``IndexDataCacheFile._load_index`` does) and every data
    file it names is there and not empty."""
    try:
        with open(index, "rb") as f:
            pickle.load(f)                              # (numba's version)
            _stamp, overloads = pickle.loads(f.read())
        return all((index.parent / name).stat().st_size > 0 for name in overloads.values())
    except Exception:  # noqa: BLE001 - whatever a damaged pickle raises
        return False


def discard_damaged() -> int:
    """Remove, with a warning, every index file of :data:`CACHE` that cannot be read or names a data
    file that is missing or empty; how many. (Run before a start trusts a ready mark: what it
    removed is then compiled in the background as on a cold start, not before the first frame.)"""
    if CACHE.path is None:
        return 0
    damaged = [index for index in CACHE.path.rglob("*.nbi") if not _index_sound(index)]
    for index in damaged:
        log.warning(f"pixelsand: a damaged compile cache file {index} was removed; compiling again")
        try:
            index.unlink()
        except OSError:
            pass
    return len(damaged)


def cached(dispatcher):
    """A numba dispatcher that caches in :data:`CACHE` (under the shared stamp), or in memory only."""
    if CACHE.path is not None:
        dispatcher._cache = _FunctionCache(dispatcher.py_func)   # (what Dispatcher.enable_caching sets)
    return dispatcher


@contextmanager
def _saving():
    """Held while a compiled function is written to the cache: numba reads a function's index, adds
    the new signature and writes it back, so two processes compiling at once (``pixelsand warm``'s
    children, two nodes starting) would otherwise lose each other's entries."""
    with open(CACHE.path / "saving.lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _cache_classes():
    from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator

    class Locator(_CacheLocator):
        """Every function in the one folder, each source file in a subfolder of its own."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file    # (numba's warning that a function cannot be cached names it)
            self._lineno = py_func.__code__.co_firstlineno
            self._path = str(CACHE.path / self.get_suitable_cache_subpath(py_file))

        def get_cache_path(self):
            return self._path

        def get_source_stamp(self):
            return STAMP

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            locator = cls(py_func, py_file)
            try:
                locator.ensure_cache_path()
            except OSError:
                return None
            return locator

    class Impl(CompileResultCacheImpl):
        _locator_classes = [Locator]

    class Cache(FunctionCache):
        """A cache file that cannot be read (truncated, garbage or empty: a full disk, a killed
        ``pixelsand warm``, two versions sharing a folder) is removed, with a warning, and the
        function compiled again, instead of every start failing until someone deletes it."""

        _impl_class = Impl

        def load_overload(self, sig, target_context):
            try:
                return super().load_overload(sig, target_context)
            except Exception as exc:  # noqa: BLE001 - whatever a damaged pickle raises
                self._discard(exc)
                return None

        def save_overload(self, sig, data):
            with _saving():
                self._save_or_discard(sig, data)

        def _save_or_discard(self, sig, data):
            try:
                super().save_overload(sig, data)
            except Exception as exc:  # noqa: BLE001 - a damaged index it reads first
                self._discard(exc)
                try:
                    super().save_overload(sig, data)
                except Exception as again:  # noqa: BLE001 - (a full disk): it runs, uncached
                    log.warning(f"pixelsand: cannot write the compile cache in {CACHE.path} "
                                f"({type(again).__name__}: {again}); it compiles again next time")

        def _discard(self, exc: Exception) -> None:
            log.warning(f"pixelsand: a damaged compile cache file in {CACHE.path} ({type(exc).__name__}: {exc}) "
                        "was removed; compiling again")
            try:
                os.remove(self._cache_file._index_path)
            except OSError:
                pass

    return Cache


try:
    STAMP = source_stamp()
except ImportError:     # no numba: nothing is compiled
    STAMP, CACHE = "", CacheLocation(None, "numba is not installed: no compiled CPU step")
else:
    CACHE = locate(STAMP)
    _FunctionCache = _cache_classes()
