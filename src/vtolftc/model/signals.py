"""Time signals for faults (8)-(9), (13)-(14) and disturbances (47).

A signal is written as a short expression in ``t`` (seconds), e.g. the paper's thrust
bias (48) ``"0.4*sin(2*t + 0.2) - 0.4*exp(-0.3*t)"``. The expression is parsed once,
safely (Python's ``ast``, no ``eval``), into a sum of terms

    c,   c*t,   c*sin(a*t + b),   c*cos(a*t + b),   c*exp(a*t)

which is what every signal in the paper is, and which a compiled kernel evaluates without
calling back into Python. A channel is zero before its onset time; after it, ``t`` in the
expression is the absolute time (``clock = "absolute"``) or the time since onset
(``clock = "since_onset"``).

A disturbance that is not such a sum (state-dependent, piecewise, recorded) is given to
``vtolftc.sim.run`` as a compiled function instead; see ``vtolftc.sim.run``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import leaf
from ..base import elementary
from ..base.expressions import TERM_CONST, TERM_COS, TERM_EXP, TERM_RAMP, TERM_SIN, parse_terms  # noqa: F401


@dataclass(frozen=True)
class SignalBank:
    """Packed channels for the kernels.

    Attributes:
        terms: (n_terms, 4) rows ``[kind, c, a, b]``.
        start: (n_channels + 1,) int64, terms of channel k are ``terms[start[k]:start[k+1]]``.
        onset: (n_channels,) switch-on time of each channel [s].
        since_onset: (n_channels,) 1.0 where ``t`` counts from the onset.
    """

    terms: np.ndarray
    start: np.ndarray
    onset: np.ndarray
    since_onset: np.ndarray

    @staticmethod
    def build(channels: list[list[tuple[int, float, float, float]]], onset, since_onset) -> SignalBank:
        start = np.zeros(len(channels) + 1, dtype=np.int64)
        rows = []
        for k, ch in enumerate(channels):
            rows.extend(ch)
            start[k + 1] = len(rows)
        terms = np.array(rows, dtype=np.float64).reshape(-1, 4)
        return SignalBank(
            terms=terms,
            start=start,
            onset=np.asarray(onset, dtype=np.float64),
            since_onset=np.asarray(since_onset, dtype=np.float64),
        )

    def in_use(self) -> int:
        """How many channels the loop evaluates: up to the last one with terms (0: none has any)."""
        with_terms = np.flatnonzero(np.diff(self.start))
        return int(with_terms[-1]) + 1 if with_terms.size else 0

    def head(self, m: int | None = None) -> tuple:
        """``(terms, start, onset, since_onset)`` of the first ``m`` channels (default ``in_use()``), as views:
        the arrays the loop evaluates. The channels after them are 0 in every buffer the loop writes the
        signals into (zeroed where it is made), so they are not evaluated at every step: a quadrotor's
        channels of rotors 5-8, and those of every rotor in a scenario without rotor faults."""
        m = self.in_use() if m is None else m
        return self.terms, self.start[: m + 1], self.onset[:m], self.since_onset[:m]

    def evaluate(self, times) -> np.ndarray:
        """Every channel at each time: (len(times), n_channels)."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        out = np.empty((times.size, self.onset.size))
        eval_grid(self.terms, self.start, self.onset, self.since_onset, times, out)
        return out


@leaf
def eval_channels(terms, start, onset, since_onset, n_ch, t, out):
    """The first ``n_ch`` channels at time ``t`` into ``out[:n_ch]``."""
    for ch in range(n_ch):
        s0 = start[ch]
        s1 = start[ch + 1]
        if s0 == s1 or t < onset[ch]:
            out[ch] = 0.0
            continue
        tau = t - onset[ch] if since_onset[ch] != 0.0 else t
        acc = 0.0
        for k in range(s0, s1):
            kind = int(terms[k, 0])
            c = terms[k, 1]
            if kind == TERM_CONST:
                acc += c
            elif kind == TERM_RAMP:
                acc += c * tau
            elif kind == TERM_SIN:
                acc += c * elementary.sin(elementary.angle(terms[k, 2] * tau + terms[k, 3]))
            elif kind == TERM_COS:
                acc += c * elementary.cos(elementary.angle(terms[k, 2] * tau + terms[k, 3]))
            else:
                acc += c * elementary.exp(terms[k, 2] * tau)
        out[ch] = acc


@leaf
def eval_grid(terms, start, onset, since_onset, times, out):
    """eval_channels at each of ``times`` into ``out`` (n_times, n_channels)."""
    for i in range(times.shape[0]):
        eval_channels(terms, start, onset, since_onset, onset.shape[0], times[i], out[i])
