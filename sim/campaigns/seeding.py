"""Per-trial random streams, built for a whole chunk at once.

Trial i of a campaign with seed s draws from ``default_rng(SeedSequence(s,
spawn_key=(i,)))``: child i of ``SeedSequence(s)``. Building one costs ~20 us, about
half of it in ``SeedSequence``'s Python-level hashing and half in ``PCG64`` asking it
for its state, which at tens of thousands of trials a second is a large part of a
trial. :func:`spawned_states` runs numpy's ``SeedSequence`` algorithm
(``numpy/random/bit_generator.pyx``: ``mix_entropy`` over the assembled entropy, then
``generate_state``) vectorized over the trial indices, in wrapping uint32 arithmetic;
:func:`spawned_generators` hands each state to ``PCG64`` through a
:class:`FixedSeedSequence`, so the generators are the very same streams
(``tests/test_sim_trials.py`` holds them equal draw for draw to numpy's, for seeds and
indices of one and several 32-bit words).

Examples
--------
>>> import numpy as np
>>> ours = spawned_generators(7, [0, 5])
>>> ref = [np.random.default_rng(np.random.SeedSequence(7).spawn(6)[i]) for i in (0, 5)]
>>> [a.random() == b.random() for a, b in zip(ours, ref)]
[True, True]
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.random.bit_generator import ISpawnableSeedSequence

__all__ = ["spawned_states", "spawned_generators", "FixedSeedSequence"]

# numpy's SeedSequence constants (bit_generator.pyx), and its pool of 4 uint32 words.
_INIT_A, _MULT_A = 0x43B0D7E5, 0x931E8875
_INIT_B, _MULT_B = 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_POOL = 4
_MASK = 0xFFFFFFFF
# PCG64 takes 4 uint64 words (8 uint32 ones) of state from its seed sequence.
_PCG64_WORDS = 4


def _words(x: int) -> list[int]:
    """A non-negative int as little-endian uint32 words (0 is one word), as numpy splits it."""
    out = []
    while True:
        out.append(x & _MASK)
        x >>= 32
        if not x:
            return out


class _Hash:
    """numpy's ``hashmix`` with its running constant (a Python int, advanced per call)."""

    def __init__(self) -> None:
        self.const = _INIT_A

    def __call__(self, v: np.ndarray) -> np.ndarray:
        v = v ^ np.uint32(self.const)
        self.const = (self.const * _MULT_A) & _MASK
        v = v * np.uint32(self.const)  # uint32 arrays wrap, as the C code does
        return v ^ (v >> np.uint32(16))


def _mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    r = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
    return r ^ (r >> np.uint32(16))


def spawned_states(seed: int, indices: Iterable[int], n_words: int = _PCG64_WORDS) -> np.ndarray:
    """``SeedSequence(seed, spawn_key=(i,)).generate_state(n_words, np.uint64)`` per index.

    Parameters
    ----------
    seed : int
        Non-negative (any size).
    indices : iterable of int
        Non-negative trial indices, all below 2**32 or all at or above it (each word
        count is one vectorized pass).
    n_words : int
        uint64 words per state.

    Returns
    -------
    numpy.ndarray of uint64, shape (len(indices), n_words)

    Raises
    ------
    ValueError
        Indices of different 32-bit word counts in one call.

    Examples
    --------
    >>> import numpy as np
    >>> states = spawned_states(7, [0, 3])
    >>> states.shape, states.dtype.name
    ((2, 4), 'uint64')
    >>> ref = np.random.SeedSequence(7, spawn_key=(3,)).generate_state(4, np.uint64)
    >>> bool((states[1] == ref).all())
    True
    """
    idx = [int(i) for i in indices]
    if not idx:
        return np.zeros((0, n_words), np.uint64)
    if max(idx) <= _MASK:  # one word each: no per-index splitting
        spawn = np.array(idx, np.uint32)[:, None]
    else:
        spawn = [_words(i) for i in idx]
        if any(len(w) != len(spawn[0]) for w in spawn):
            raise ValueError("indices of different word counts: split them")
    run = _words(int(seed))
    # A spawned sequence pads its run entropy to the pool size (get_assembled_entropy).
    run += [0] * (_POOL - len(run))
    n = len(idx)
    entropy = [np.full(n, w, np.uint32) for w in run]
    entropy += list(np.array(spawn, np.uint32).T)  # spawn key words, one array each
    h = _Hash()
    mixer = [h(entropy[i]) if i < len(entropy) else h(np.zeros(n, np.uint32)) for i in range(_POOL)]
    for src in range(_POOL):
        for dst in range(_POOL):
            if src != dst:
                mixer[dst] = _mix(mixer[dst], h(mixer[src]))
    for src in range(_POOL, len(entropy)):
        for dst in range(_POOL):
            mixer[dst] = _mix(mixer[dst], h(entropy[src]))
    const = _INIT_B
    out = []
    for i in range(2 * n_words):
        v = mixer[i % _POOL] ^ np.uint32(const)
        const = (const * _MULT_B) & _MASK
        v = v * np.uint32(const)
        out.append(v ^ (v >> np.uint32(16)))
    words = np.ascontiguousarray(np.stack(out, axis=1), dtype="<u4")
    return words.view("<u8").astype(np.uint64)


class FixedSeedSequence(ISpawnableSeedSequence):
    """A seed sequence that hands out a precomputed state: child ``index`` of ``seed``.

    ``spawn`` (for ``Generator.spawn``) goes to the real ``SeedSequence(seed,
    spawn_key=(index,))``, built on first use.

    Parameters
    ----------
    state : numpy.ndarray of uint64
        The state :func:`spawned_states` computed for this child.
    seed : int
        The campaign seed.
    index : int
        The trial index (the spawn key).

    Examples
    --------
    >>> import numpy as np
    >>> fixed = FixedSeedSequence(spawned_states(7, [3])[0], 7, 3)
    >>> ours = np.random.Generator(np.random.PCG64(fixed)).random(3)
    >>> ref = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(3,))).random(3)
    >>> bool((ours == ref).all()), fixed.real.spawn_key
    (True, (3,))
    """

    __slots__ = ("_state", "_seed", "_index", "_real")

    def __init__(self, state: np.ndarray, seed: int, index: int) -> None:
        self._state = state
        self._seed = seed
        self._index = index
        self._real: np.random.SeedSequence | None = None

    def generate_state(self, n_words: int, dtype=np.uint32) -> np.ndarray:
        """The precomputed state when it is what is asked for, else numpy's.

        Examples
        --------
        >>> real = np.random.SeedSequence(7, spawn_key=(3,))
        >>> fixed = FixedSeedSequence(spawned_states(7, [3])[0], 7, 3)
        >>> bool((fixed.generate_state(4, np.uint64) == real.generate_state(4, np.uint64)).all())
        True
        >>> bool((fixed.generate_state(3) == real.generate_state(3)).all())  # not precomputed
        True
        """
        if np.dtype(dtype) == np.uint64 and n_words == len(self._state):
            return self._state.copy()
        return self.real.generate_state(n_words, dtype)

    @property
    def real(self) -> np.random.SeedSequence:
        """The equivalent ``numpy.random.SeedSequence``."""
        if self._real is None:
            self._real = np.random.SeedSequence(self._seed, spawn_key=(self._index,))
        return self._real

    def spawn(self, n_children: int) -> list[np.random.SeedSequence]:
        """The real sequence's next ``n_children`` children.

        Examples
        --------
        >>> fixed = FixedSeedSequence(spawned_states(7, [3])[0], 7, 3)
        >>> [child.spawn_key for child in fixed.spawn(2)]
        [(3, 0), (3, 1)]
        """
        return self.real.spawn(n_children)


def spawned_generators(seed: int, indices: Iterable[int]) -> list[np.random.Generator]:
    """``default_rng(SeedSequence(seed, spawn_key=(i,)))`` for each index, the same streams.

    Parameters
    ----------
    seed : int
        The campaign seed, non-negative.
    indices : iterable of int
        Trial indices, non-negative.

    Returns
    -------
    list of numpy.random.Generator
        One PCG64 generator per index, in order.

    Raises
    ------
    ValueError
        A negative seed or index.

    Examples
    --------
    >>> import numpy as np
    >>> (g,) = spawned_generators(7, [3])
    >>> ref = np.random.default_rng(np.random.SeedSequence(7).spawn(4)[3])
    >>> bool((g.random(5) == ref.random(5)).all())
    True
    >>> spawned_generators(-1, [0])
    Traceback (most recent call last):
    ...
    ValueError: seed and trial indices must be non-negative, got seed -1
    """
    idx = [int(i) for i in indices]
    if int(seed) < 0 or any(i < 0 for i in idx):
        raise ValueError(f"seed and trial indices must be non-negative, got seed {seed}")
    if any(i > _MASK for i in idx):  # beyond any campaign's size: numpy's own, slowly
        return [np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,))) for i in idx]
    states = spawned_states(seed, idx)
    return [
        np.random.Generator(np.random.PCG64(FixedSeedSequence(st, int(seed), i)))
        for st, i in zip(states, idx, strict=True)
    ]
