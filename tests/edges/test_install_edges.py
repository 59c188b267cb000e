"""Any install runs: the compiled kernels' cache on a read-only install, a damaged cache, PVFC_JIT and PVFC_THREADS.

The read-only runs copy the installed package (pvfc, with fields and robots as pvfc.fields and
pvfc.robots, as pyproject's package-dir maps them) into a folder made read-only, with a read-only
HOME, and run ``python -m pvfc.cli`` from it. Root ignores file permissions, and the suite runs as
root here, so the run drops the capabilities that let it (``setpriv --bounding-set
-dac_override,-dac_read_search``): the interpreter under /root stays readable to it, which it is
not to an unprivileged user. Each run checks first that it really cannot write the copy.
"""

from __future__ import annotations

import importlib
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import pvfc
import pvfc.fields
import pvfc.robots
from pvfc import jit as jit_module
from pvfc.errors import CompileCacheWarning, InvalidParameterError
from pvfc.fields import field

numba = pytest.importorskip("numba")

CAPABILITIES = "-dac_override,-dac_read_search"  # what lets root write where permissions say no


def unprivileged() -> list[str]:
    """The command prefix that makes a process obey file permissions; the test is skipped only if none exists."""
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without setpriv: no way to make a process obey read-only permissions")
    return [setpriv, f"--bounding-set={CAPABILITIES}", f"--inh-caps={CAPABILITIES}"]


def read_only(*folders: Path) -> None:
    for folder in folders:
        for path in [folder, *folder.rglob("*")]:
            mode = path.lstat().st_mode
            path.chmod(stat.S_IMODE(mode) & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def writable(*folders: Path) -> None:  # so that pytest can remove what the test made
    for folder in folders:
        for path in [folder, *folder.rglob("*")]:
            path.chmod(stat.S_IMODE(path.lstat().st_mode) | stat.S_IWUSR)


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    """A copy of the installed package, as site-packages would hold it, without any compiled cache."""
    site = tmp_path_factory.mktemp("site")
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.pyc")
    package = site / "pvfc"
    shutil.copytree(Path(pvfc.__file__).parent, package, ignore=ignore)
    for name, module in (("fields", pvfc.fields), ("robots", pvfc.robots)):
        shutil.rmtree(package / name, ignore_errors=True)
        shutil.copytree(Path(module.__file__).parent, package / name, ignore=ignore)
    read_only(site)
    yield site
    writable(site)


def run_pvfc(
    install: Path, home: Path, cwd: Path, *args: str, **environment: str
) -> subprocess.CompletedProcess:
    """``python -m pvfc.cli ARGS`` from ``install`` with HOME = ``home``, obeying file permissions."""
    env = {
        key: value
        for key, value in os.environ.items()
        if not key.startswith(("NUMBA_", "XDG_", "MPL", "PVFC_")) and key != "PYTHONPATH"
    }
    env.update(HOME=str(home), PYTHONPATH=str(install), **environment)
    probe = (  # the run imports the copy, and cannot write it
        "import pvfc, pvfc.fields, pvfc.robots\n"
        "print(pvfc.__file__, pvfc.fields.__file__, pvfc.robots.__file__, flush=True)\n"
        f"open({str(install / 'pvfc' / 'probe')!r}, 'w')\n"
    )
    check = subprocess.run(
        [*unprivileged(), sys.executable, "-c", probe], env=env, capture_output=True, text=True, cwd=cwd
    )
    assert check.returncode != 0 and "PermissionError" in check.stderr, "the copy is writable to the run"
    assert all(path.startswith(str(install)) for path in check.stdout.split()), check.stdout
    command = [*unprivileged(), sys.executable, "-m", "pvfc.cli", *args]
    return subprocess.run(command, env=env, capture_output=True, text=True, cwd=cwd, timeout=300)


def two_task(install: Path, home: Path, tmp_path: Path, **environment: str) -> subprocess.CompletedProcess:
    out = tmp_path / "run.npz"
    result = run_pvfc(
        install,
        home,
        tmp_path,
        "run",
        "two-task",
        "--duration",
        "0.2",
        "--no-plot",
        "--no-progress",
        "--out",
        str(out),
        **environment,
    )
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    with np.load(out) as data:
        assert data["q"].shape == (len(data["t"]), 2) and np.all(np.isfinite(data["q"]))
    return result


def test_a_read_only_install_with_a_read_only_home_runs_with_one_line_of_warning(install, tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    read_only(home)
    try:
        result = two_task(install, home, tmp_path)
    finally:
        writable(home)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("pvfc: warning: no writable folder for the compiled kernels' cache")
    assert "compiling them in memory" in lines[0] and "NUMBA_CACHE_DIR" in lines[0]
    assert not list(install.rglob("*.nbi")) and not list(home.rglob("*"))  # nothing written anywhere


def test_with_the_jit_off_a_read_only_install_says_nothing(install, tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    read_only(home)
    try:
        result = two_task(install, home, tmp_path, PVFC_JIT="off")
    finally:
        writable(home)
    assert result.stderr.strip() == ""


def test_a_read_only_install_caches_in_the_users_folder_and_rebuilds_a_truncated_entry(install, tmp_path):
    """numba's own user folder read-only, pvfc's writable: the kernels are cached there, silently.

    Then every cached entry is truncated: the next run rebuilds them with one line, and the run
    after it loads them again without a word.
    """
    home = tmp_path / "home"
    (home / ".cache" / "numba").mkdir(parents=True)
    read_only(home / ".cache" / "numba")
    try:
        first = two_task(install, home, tmp_path)
        assert first.stderr.strip() == ""
        cached = sorted((home / ".cache" / "pvfc" / "numba").rglob("*.nbc"))
        indexes = sorted((home / ".cache" / "pvfc" / "numba").rglob("*.nbi"))
        assert cached and indexes and not list(install.rglob("*.nbi"))
        for path in cached[::2] + indexes[1::2]:  # data files and index files both
            path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        second = two_task(install, home, tmp_path)
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1, second.stderr
        assert lines[0].startswith("pvfc: warning: damaged compiled-kernel cache in ")
        assert (
            str(home / ".cache" / "pvfc" / "numba") in lines[0]
            and "compiled it again and rewrote it" in lines[0]
        )
        third = two_task(install, home, tmp_path)
        assert third.stderr.strip() == ""
    finally:
        writable(home)


# the cache in-process, on a kernel of a module of its own (its cache lands beside it)

KERNEL = textwrap.dedent(
    """
    def scaled_sum(x, factor):
        total = 0.0
        for i in range(x.shape[0]):
            total += factor * x[i]
        return total
    """
)


@pytest.fixture
def kernel_module(tmp_path, monkeypatch):
    name = f"pvfc_kernel_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{name}.py").write_text(KERNEL)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(jit_module, "_WARNED", set())
    monkeypatch.delenv("PVFC_JIT", raising=False)
    module = importlib.import_module(name)
    yield module, tmp_path / "__pycache__"
    sys.modules.pop(name, None)


def cache_warnings(call):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = call()
    return value, [str(w.message) for w in caught if issubclass(w.category, CompileCacheWarning)]


@pytest.mark.parametrize("damage", ["truncated data", "truncated index", "empty data", "garbage index"])
def test_a_damaged_cache_entry_is_rebuilt_and_reported_once(kernel_module, damage):
    module, cache = kernel_module
    x = np.arange(5.0)
    value, said = cache_warnings(lambda: jit_module._compile(module.scaled_sum)(x, 2.0))
    assert value == 20.0 and said == []
    (data,) = cache.glob("*.nbc")
    (index,) = cache.glob("*.nbi")
    target = data if "data" in damage else index
    content = target.read_bytes()
    target.write_bytes(
        {"truncated": content[: len(content) // 2], "empty": b"", "garbage": b"\x80\x05not a pickle"}[
            damage.split()[0]
        ]
    )
    rebuilt = jit_module._compile(module.scaled_sum)
    value, said = cache_warnings(lambda: rebuilt(x, 2.0))
    assert value == 20.0
    assert len(said) == 1 and said[0].startswith(f"damaged compiled-kernel cache in {cache}")
    assert "compiled it again and rewrote it" in said[0]
    assert rebuilt.stats.cache_misses and not rebuilt.stats.cache_hits
    again = jit_module._compile(module.scaled_sum)  # a later process: the rewritten entry loads
    value, said = cache_warnings(lambda: again(x, 2.0))
    assert value == 20.0 and said == [] and again.stats.cache_hits


def test_a_cache_that_cannot_be_written_leaves_the_kernel_in_memory(kernel_module, monkeypatch):
    from numba.core.caching import IndexDataCacheFile

    module, _ = kernel_module

    def full_disk(self, name, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(IndexDataCacheFile, "_save_data", full_disk)
    kernel = jit_module._compile(module.scaled_sum)
    value, said = cache_warnings(lambda: kernel(np.ones(3), 1.0))
    assert value == 3.0
    assert (
        len(said) == 1
        and "could not write the compiled-kernel cache" in said[0]
        and "No space left" in said[0]
    )


def test_one_warning_per_process_however_many_kernels(kernel_module, monkeypatch):
    module, _ = kernel_module

    def no_locator(kernel):
        raise RuntimeError("cannot cache function: no locator available")

    monkeypatch.setattr(jit_module, "_kernel_cache_class", lambda: no_locator)
    first, said = cache_warnings(lambda: jit_module._compile(module.scaled_sum))
    assert len(said) == 1 and "compiling them in memory" in said[0]
    second, said = cache_warnings(lambda: jit_module._compile(module.scaled_sum))
    assert said == []
    assert first(np.ones(2), 2.0) == second(np.ones(2), 2.0) == 4.0


def test_the_numba_cache_classes_pvfc_extends_are_there():
    """pvfc overrides numba's FunctionCache and its locator list: a numba that renames them fails here first."""
    cache_class = jit_module._kernel_cache_class()
    from numba.core.caching import FunctionCache, InTreeCacheLocator

    assert issubclass(cache_class, FunctionCache)
    locators = cache_class._impl_class._locator_classes
    assert locators.index(InTreeCacheLocator) < len(locators) - 1  # numba's own folders first
    assert locators[-1].__name__ == "UserCacheLocator"
    dispatcher = jit_module._compile(field._difference_quotient)
    assert isinstance(dispatcher._cache, cache_class)


@pytest.mark.parametrize(
    ("setting", "compiled"),
    [
        ("1", True),
        ("0", False),
        ("off", False),
        ("OFF", False),
        ("False", False),
        ("no", False),
        ("on", True),
        ("TRUE", True),
        ("yes", True),
    ],
)
def test_pvfc_jit_values(monkeypatch, setting, compiled):
    monkeypatch.setenv("PVFC_JIT", setting)
    monkeypatch.setattr(jit_module, "_COMPILED", {})
    kernel = jit_module.compiled(field._difference_quotient)
    assert (kernel is not field._difference_quotient) is compiled
    assert jit_module.jit_enabled() is compiled


@pytest.mark.parametrize("setting", ["", "2", "maybe", "offf", " 0", "0 ", "nope", "１"])
def test_a_bad_pvfc_jit_is_refused_by_name_at_the_first_kernel(monkeypatch, setting):
    monkeypatch.setenv("PVFC_JIT", setting)
    monkeypatch.setattr(jit_module, "_COMPILED", {})
    with pytest.raises(InvalidParameterError, match=rf"PVFC_JIT = {setting!r}; expected 1 or 0"):
        jit_module.compiled(field._difference_quotient)


@pytest.mark.parametrize(
    ("variable", "setting"), [("PVFC_JIT", "maybe"), ("PVFC_THREADS", "abc"), ("PVFC_THREADS", "0")]
)
def test_a_bad_setting_never_breaks_import_and_is_one_line_at_the_cli(tmp_path, variable, setting):
    env = {**os.environ, variable: setting}
    imported = subprocess.run(
        [sys.executable, "-c", "import pvfc, pvfc.fields, pvfc.cli"], env=env, capture_output=True
    )
    assert imported.returncode == 0, imported.stderr
    for command in (
        ["run", "two-task", "--duration", "0.1", "--no-plot"],
        ["sweep", str(tmp_path / "none.toml")],
    ):
        result = subprocess.run(
            [sys.executable, "-m", "pvfc.cli", *command],
            env=env,
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert lines == [lines[0]] and lines[0].startswith(
            f"pvfc: error: environment variable {variable} = {setting!r}"
        )
    listed = subprocess.run(
        [sys.executable, "-m", "pvfc.cli", "list"], env=env, capture_output=True, text=True
    )
    assert listed.returncode == 0 and "two-task" in listed.stdout  # list uses neither
