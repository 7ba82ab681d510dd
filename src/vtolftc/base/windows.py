"""The time windows the metrics are measured over, named once (every metric, check and report
that speaks of "onset + 10 s" or "the last 10 s" reads them here; ``sim.metric_defs`` declares the
window of every metric).

* ``SETTLE_S``: the default of ``metrics.settle_time``: the settled RMS error
  (``pos_err_rms_settled``) is measured over [first fault onset + settle_time, end], the time the
  law is given to recover before its error is counted [s].
* ``MIN_WINDOW_S``, ``MIN_WINDOW_SAMPLES``: a window shorter than MIN_WINDOW_S or holding fewer
  integration steps than MIN_WINDOW_SAMPLES gives no RMS (None, and a warning before the run):
  one sample is not an RMS.
* ``TAIL_S``: the torque-reversal rate is counted over the last TAIL_S of a run [s]; the batch
  engine keeps that much of each run's log.
"""

SETTLE_S = 10.0
MIN_WINDOW_S = 2.0
MIN_WINDOW_SAMPLES = 100
TAIL_S = 10.0


def window_too_short(seconds: float, samples: float) -> bool:
    """Whether a window of ``seconds`` holding ``samples`` integration steps is too short for an RMS."""
    return not (seconds >= MIN_WINDOW_S - 1e-9 and samples >= MIN_WINDOW_SAMPLES)
