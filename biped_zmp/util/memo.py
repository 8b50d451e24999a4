"""Objects built from hashable parameters and kept by them, so that a run that asks for the
same linkage or scalars several times builds them once."""

from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

__all__ = ["BoundedMemo"]

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class BoundedMemo(Generic[K, V]):
    """``memo(params)`` is ``build(params)``, built once per equal ``key(params)`` (the
    parameters themselves by default) and kept (the oldest dropped beyond ``limit``).
    Unhashable keys (a field holding an array) are built every time.  The kept objects are
    shared: callers must not change them.  A key that is not the parameters (``id``, or a
    few of their fields) is the caller's promise that equal keys build equal objects."""

    def __init__(
        self, build: Callable[[K], V], limit: int, key: Callable[[K], Hashable] | None = None
    ):
        if limit < 1:
            raise ValueError(f"BoundedMemo.limit = {limit!r} is outside the allowed range: >= 1")
        self._build = build
        self._limit = limit
        self._key = key
        self._held: dict = {}

    def __call__(self, params: K) -> V:
        key = params if self._key is None else self._key(params)
        try:
            held = self._held.get(key)
        except TypeError:
            return self._build(params)
        if held is None:
            held = self._build(params)
            if len(self._held) >= self._limit:
                del self._held[next(iter(self._held))]
            self._held[key] = held
        return held

    def __len__(self) -> int:
        return len(self._held)

    def clear(self) -> None:
        """Drop every kept object (the next calls build again)."""
        self._held.clear()
