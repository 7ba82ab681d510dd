"""The time windows the metrics are measured over, named once (every metric, check and report
that speaks of "onset + 10 s" or "the last 10 s" reads them here).

* ``SETTLE_S``: the after-fault RMS error is measured over [first fault onset + SETTLE_S, end]:
  the time the law is given to recover before its error is counted [s].
* ``TAIL_S``: the torque-reversal rate is counted over the last TAIL_S of a run [s]; the batch
  engine keeps that much of each run's log.
"""

SETTLE_S = 10.0
TAIL_S = 10.0
