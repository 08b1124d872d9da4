"""Renders shared by several checks of one module, cached per ``render`` callable.

A check module renders a scene once and lets several checks measure it (as the tests' module
fixtures did). The cache is keyed by the callable itself, never by its ``id``: an ``id`` is reused
after the callable is collected, and a new renderer (another variant, another seed) would then
receive the old one's images. The callable is held weakly, so its entries go with it; one that
cannot be weakly referenced is held strongly instead (its ``id`` then cannot be reused while the
entry lives).
"""

from __future__ import annotations

import weakref
from typing import Any


class PerRender:
    """A mapping from ``render`` or ``(render, *rest)`` to a value.

    Examples
    --------
    >>> cache = PerRender()
    >>> def render(scene):
    ...     return scene
    >>> (render, 1) in cache
    False
    >>> cache[(render, 1)] = "image"
    >>> cache[(render, 1)], (render, 2) in cache
    ('image', False)
    >>> del render  # the entry goes with its callable
    >>> len(cache)
    0
    """

    def __init__(self) -> None:
        self._weak: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._strong: dict[int, tuple[Any, dict]] = {}

    @staticmethod
    def _split(key) -> tuple[Any, tuple]:
        return (key[0], tuple(key[1:])) if isinstance(key, tuple) else (key, ())

    def _bucket(self, render, create: bool) -> dict | None:
        try:
            if create:
                return self._weak.setdefault(render, {})
            return self._weak.get(render)
        except TypeError:  # not weakly referenceable
            if create:
                return self._strong.setdefault(id(render), (render, {}))[1]
            held = self._strong.get(id(render))
            return held[1] if held is not None and held[0] is render else None

    def __contains__(self, key) -> bool:
        render, rest = self._split(key)
        bucket = self._bucket(render, create=False)
        return bucket is not None and rest in bucket

    def __getitem__(self, key):
        render, rest = self._split(key)
        bucket = self._bucket(render, create=False)
        if bucket is None or rest not in bucket:
            raise KeyError(key)
        return bucket[rest]

    def __setitem__(self, key, value) -> None:
        render, rest = self._split(key)
        self._bucket(render, create=True)[rest] = value

    def __len__(self) -> int:
        return sum(len(b) for b in self._weak.values()) + sum(len(b) for _, b in self._strong.values())
