"""One cache for what is derived from a synthesis: computed once per synthesis object.

A `Synthesis` compares by identity, so it can key a weak dictionary: an entry lives as
long as the synthesis does.  The code expressions, the closed loop's CasADi graph, the
linearization report and the LQR design are each computed once this way.
"""

from __future__ import annotations

import functools
import weakref
from typing import Any, Callable, TypeVar

__all__ = ["per_synthesis"]

T = TypeVar("T")


def per_synthesis(fn: Callable[..., T]) -> Callable[..., T]:
    """Cache ``fn(synthesis)`` per synthesis object (weakly); calls with more arguments are not cached.

    Parameters
    ----------
    fn : callable
        A function whose first argument is a synthesis.

    Returns
    -------
    callable
        The cached function; ``cache_clear()`` empties its cache.
    """
    results: "weakref.WeakKeyDictionary[object, T]" = weakref.WeakKeyDictionary()

    @functools.wraps(fn)
    def cached(synthesis: object, *args: Any, **kwargs: Any) -> T:  # object: core cannot import Synthesis
        if args or kwargs:
            return fn(synthesis, *args, **kwargs)
        if synthesis not in results:
            results[synthesis] = fn(synthesis)
        return results[synthesis]
    cached.cache_clear = results.clear  # type: ignore[attr-defined]
    return cached
