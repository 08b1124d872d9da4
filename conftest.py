"""Root pytest configuration shared by the tests and the doctests."""

import os
import shutil
import tempfile

import numpy as np
import pytest

_CACHE_ENV: dict[str, str | None] = {}


def pytest_configure(config):
    """The run's own cache folder: lenssim's glass table and LLVM probe (``$XDG_CACHE_HOME/lenssim``)
    are built into a temporary ``XDG_CACHE_HOME`` for the session, inherited by the tests' child
    processes, never into the user's ``~/.cache``. A test of the cache itself sets its own."""
    _CACHE_ENV["old"] = os.environ.get("XDG_CACHE_HOME")
    _CACHE_ENV["dir"] = tempfile.mkdtemp(prefix="lenssim-test-cache-")
    os.environ["XDG_CACHE_HOME"] = _CACHE_ENV["dir"]


def pytest_unconfigure(config):
    if "dir" not in _CACHE_ENV:
        return
    if _CACHE_ENV["old"] is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = _CACHE_ENV["old"]
    shutil.rmtree(_CACHE_ENV.pop("dir"), ignore_errors=True)


@pytest.fixture(autouse=True)
def _default_numpy_printing():
    # colour-science switches numpy to legacy="1.13" printing on import; doctests must not depend
    # on whether some earlier test imported it.
    with np.printoptions(legacy=False):
        yield
